// plate_fe: rectangular Kirchhoff plate of ACM elements with point or PZT collocated pairs and
// point disturbances (thesis Sec. 2.3.2, 2.3.3, 2.3.5, 5.1-5.4; tensor-product remeshing, Fig. 5.3).
#pragma once

#include "fe_common/modal_analysis.hpp"
#include "fe_common/support.hpp"
#include "flexloc/structure.hpp"

#include <string>
#include <vector>

namespace flexloc::fe {

using EdgeSupport = Support;

/// A collocated PZT pair: actuator patch on top, identical sensor patch below, over
/// [x, x + length_x] x [y, y + length_y] (Table 6.10 defaults).
struct PlatePatch {
    double length_x = 0.24, length_y = 0.24;  ///< [m]
    int elements_x = 2, elements_y = 2;       ///< elements across the patch, kept as it moves (Sec. 5.4)
    double thickness = 0.003;                 ///< h_p [m]
    double rho = 7500.0;                      ///< [kg/m^3]
    double c11 = 1.4e11, c12 = 7.8e10, c22 = 1.4e11, c66 = 3.9e9;  ///< [Pa]
    double e31 = -5.2, e32 = 5.2;             ///< [C/m^2]
    double eps33 = 0.75;                      ///< [F/m]
    double lever_arm = 0.0;                   ///< multiplies K_uphi only [m]; 0: the physical (h + h_p) / 2
};

struct PlatePair {
    std::string label;
    double x = 0.0, y = 0.0;  ///< point: the pair; patch: its lower-left corner [m]
    bool is_patch = false;
    PlatePatch patch;
};

struct PlateDisturbance {
    std::string label;
    double x = 0.0, y = 0.0;
};

struct PlateConfig {
    double length_x = 2.4, length_y = 2.4, thickness = 0.005;
    double E = 21e10, rho = 7800.0, nu = 0.3;
    int modes = 10;
    double damping = 0.001;
    int elements_x = 8, elements_y = 8;  ///< base mesh: element sides at most length / elements
    /// Edges x = 0, x = L_x, y = 0, y = L_y.
    EdgeSupport left = EdgeSupport::simply_supported, right = EdgeSupport::simply_supported,
                bottom = EdgeSupport::simply_supported, top = EdgeSupport::simply_supported;
    std::vector<PlatePair> pairs;
    std::vector<PlateDisturbance> disturbances;
    ModalOptions modal;

    double rigidity() const { return E * thickness * thickness * thickness / (12.0 * (1.0 - nu * nu)); }
};

class PlateModel : public StructureModel {
public:
    explicit PlateModel(PlateConfig config);

    std::vector<std::string> design_variables() const override;
    Vec initial_design() const override;
    Bounds design_bounds() const override;
    ModalPlant modal_plant(const Vec& x, bool derivatives) const override;

    FeSystem system(const Vec& x, bool derivatives) const;
    int free_dofs(const Vec& x) const { return static_cast<int>(system(x, false).stiffness.rows()); }
    const PlateConfig& config() const { return config_; }

private:
    PlateConfig config_;
};

PlateConfig plate_config_from(const StructureSetup& setup);
/// The keys of [structure], of each [[actuator]] and of each [[disturbance]] (README.md lists them).
Options<PlateConfig> plate_options();
Options<PlatePair> plate_pair_options();
Options<PlateDisturbance> plate_disturbance_options();

}  // namespace flexloc::fe
