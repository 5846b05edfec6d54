// beam_fe: finite-element Euler-Bernoulli beam with point or piezoelectric (PZT) collocated
// actuator/sensor pairs and point disturbances (thesis Sec. 2.3.1, 2.3.3-2.3.4, 5.1-5.4).
#pragma once

#include "fe_common/modal_analysis.hpp"
#include "fe_common/support.hpp"
#include "flexloc/structure.hpp"

#include <string>
#include <vector>

namespace flexloc::fe {

using EndSupport = Support;

/// A collocated PZT pair: an actuator patch on the top face and an identical sensor patch on the
/// bottom face, both bonded over [position, position + length].
struct BeamPatch {
    double length = 0.1;       ///< [m]
    int elements = 2;          ///< elements across the patch, constant as it moves (Sec. 5.4)
    double thickness = 0.002;  ///< h_p [m]
    double width = 0.0;        ///< b_pzt [m]; 0: the beam's width
    double E = 6.3e9;          ///< [Pa]
    double rho = 7500.0;       ///< [kg/m^3]
    double e31 = -12.0;        ///< [C/m^2]
    double eps33 = 0.7;        ///< [F/m]
    double lever_arm = 0.0;    ///< multiplies K_uphi only [m]; 0: the physical (h + h_p) / 2
};

struct BeamPair {
    std::string label;         ///< "pair1"
    double position = 0.0;     ///< point: x of the pair; patch: x of its left end [m]
    bool is_patch = false;
    BeamPatch patch;
};

struct BeamDisturbance {
    std::string label;
    double position = 0.0;
};

struct BeamConfig {
    double length = 1.0;
    double E = 1.0;            ///< [Pa], with thickness and width gives EI unless EI is given
    double rho = 1.0;          ///< [kg/m^3], with thickness and width gives rhoA unless rhoA is given
    double EI = 1.0;           ///< flexural rigidity [N m^2]
    double rhoA = 1.0;         ///< mass per length [kg/m]
    double thickness = 0.01;   ///< h, for the patches' lever arm [m]
    double width = 0.01;       ///< b, default patch width [m]
    int modes = 10;
    double damping = 0.001;
    int elements = 10;         ///< base mesh: maximum element length = length / elements
    EndSupport left = EndSupport::simply_supported, right = EndSupport::simply_supported;
    std::vector<BeamPair> pairs;
    std::vector<BeamDisturbance> disturbances;
    ModalOptions modal;
};

class BeamModel : public StructureModel {
public:
    explicit BeamModel(BeamConfig config);

    std::vector<std::string> design_variables() const override;
    Vec initial_design() const override;
    Bounds design_bounds() const override;
    ModalPlant modal_plant(const Vec& x, bool derivatives) const override;

    /// The discretized system at x (exposed for tests and the `modes` command).
    FeSystem system(const Vec& x, bool derivatives) const;
    /// Free DOFs of the model at x.
    int free_dofs(const Vec& x) const { return static_cast<int>(system(x, false).stiffness.rows()); }
    const BeamConfig& config() const { return config_; }

private:
    BeamConfig config_;
};

/// Builds the config from the validated parameter sections; checks what the declarations cannot
/// (positions against the length, patches inside the beam, enough DOFs for the modes...).
BeamConfig beam_config_from(const StructureSetup& setup);
/// The keys of [structure], of each [[actuator]] and of each [[disturbance]] (README.md lists them).
Options<BeamConfig> beam_options();
Options<BeamPair> beam_pair_options();
Options<BeamDisturbance> beam_disturbance_options();

}  // namespace flexloc::fe
