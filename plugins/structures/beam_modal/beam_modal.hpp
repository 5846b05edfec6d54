// Simply supported Euler-Bernoulli beam by assumed modes, Sec. 6.1, (6.1)-(6.3):
// phi_i(xi) = sqrt(2 / (rho A L)) sin(i pi xi / L) (mass-normalized), omega_i = (i pi)^2 sqrt(EI / (rho A L^4)).
#pragma once

#include "flexloc/plugin.hpp"
#include "flexloc/structure.hpp"

#include <vector>

namespace flexloc::beam_modal {

struct BeamSpec {
    double length = 1.0;       ///< L [m]
    double EI = 1.0;           ///< flexural rigidity [N m^2]
    double rhoA = 1.0;         ///< mass per length [kg/m]
    int modes = 10;            ///< N assumed modes
    double damping = 0.001;    ///< modal damping ratio, every mode
    double edge_margin = 0.01; ///< fraction of L: pairs stay in [margin L, (1 - margin) L]
    std::vector<double> pairs;         ///< start positions of the collocated pairs [m]
    std::vector<double> disturbances;  ///< point disturbance positions [m]
};

class BeamModal final : public StructureModel {
public:
    explicit BeamModal(BeamSpec spec);
    std::vector<std::string> design_variables() const override;
    Vec initial_design() const override;
    Bounds design_bounds() const override;
    /// Performance outputs: the deflection at each pair, then at each disturbance (Sec. 6.1).
    ModalPlant modal_plant(const Vec& x, bool derivatives) const override;

    double mode_shape(int i, double xi) const;        ///< phi_i(xi), i from 1
    double mode_slope(int i, double xi) const;        ///< d phi_i / d xi
    const BeamSpec& spec() const { return spec_; }

private:
    BeamSpec spec_;
};

/// The [structure] keys (pairs and disturbances come from their own sections).
Options<BeamSpec> beam_options();
/// Reads and checks the config (pairs and disturbances on the beam).
BeamSpec spec_from_setup(const StructureSetup& setup);
PluginInfo plugin_info();

}  // namespace flexloc::beam_modal
