// flexloc SDK: the structure interface (Sec. 2.1-2.4 of the thesis).
//
// A StructureModel turns the design vector x (the coordinates of the actuator/sensor pairs) into
// a ModalPlant: natural frequencies, modal damping and modal participation matrices of the
// mass-normalized modes (Phi' M Phi = I), with derivatives with respect to x. The framework builds
// the first modal form (2.50) and the generalized plant (2.51)-(2.60) from it.
#pragma once

#include "flexloc/parameters.hpp"
#include "flexloc/types.hpp"

#include <string>
#include <vector>

namespace flexloc {

/// Modal description of the structure at one design point. N modes, n_d disturbances,
/// n_u collocated actuator/sensor pairs, n_e displacement performance outputs.
///
/// In the first modal form (docs/design.md, "Conventions") mode i has the state [q_i, qdot_i / omega_i]:
///   A_i = [0 w; -w -2 zeta w], force input b -> B_i = [0; b / w],
///   displacement output c -> C_i = [c 0], rate output c -> C_i = [0 c w].
struct ModalPlant {
    DVec omega;                ///< N natural frequencies [rad/s]
    Vec zeta;                  ///< N modal damping ratios (independent of x)
    DMat disturbance_input;    ///< N x n_d: Phi' L_w (modal participation of each disturbance)
    DMat control_input;        ///< N x n_u: Phi' L_u (2.46)
    DMat sensor_output;        ///< n_u x N: C_yv Phi, rate sensors; collocated: control_input'
    DMat error_output;         ///< n_e x N: C_zq Phi, displacement performance outputs

    std::vector<std::string> disturbance_labels;  ///< n_d names, e.g. "d1@0.35"
    std::vector<std::string> pair_labels;         ///< n_u names, e.g. "pair1"
    std::vector<std::string> error_labels;        ///< n_e names, e.g. "w(pair1)"

    int modes() const { return static_cast<int>(omega.value.size()); }
    int design_size() const { return static_cast<int>(omega.d.size()); }
};

/// Everything the config gives a structure plugin. Each entry was validated against the plugin's
/// declared parameters (StructurePluginInfo).
struct StructureSetup {
    ParameterSet structure;                 ///< the [structure] section
    std::vector<ParameterSet> pairs;        ///< one per [[actuator]] entry
    std::vector<ParameterSet> disturbances; ///< one per [[disturbance]] entry (without "weight")
};

class StructureModel {
public:
    virtual ~StructureModel() = default;

    /// Names of the design variables in order, e.g. {"pair1.x", "pair2.x"}; its size is n.
    virtual std::vector<std::string> design_variables() const = 0;
    /// The start point given in the config.
    virtual Vec initial_design() const = 0;
    /// Box bounds that keep every pair on the structure.
    virtual Bounds design_bounds() const = 0;
    /// The modal plant at x (shapes and rules the host checks: plugin.hpp, "Contract"). With `derivatives`, every
    /// DVec/DMat carries exactly n derivatives. Throws ConfigError/NumericalError for a design it cannot model.
    virtual ModalPlant modal_plant(const Vec& x, bool derivatives) const = 0;
};

}  // namespace flexloc
