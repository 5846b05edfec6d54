// flexloc SDK: signal weightings (Sec. 2.5): build the generalized plant from the modal plant.
//
// A Weighting is a plugin kind (PluginKind::weighting, `[weights] plugin = "..."`, default
// "transfer_function"): the plugin is created once per case from the [weights] section, its keys
// of each [[disturbance]] entry and the modal plant at the start point (WeightingSetup,
// plugin.hpp), and then turns every modal plant into the weighted generalized plant.
#pragma once

#include "flexloc/parameters.hpp"
#include "flexloc/plant.hpp"
#include "flexloc/structure.hpp"

#include <string>
#include <vector>

namespace flexloc {

/// SISO weights per channel: one per disturbance (W_dist, may differ per channel, Sec. 6.1.4),
/// per sensor (W_sn), per performance output (W_er) and per control input (W_in).
struct SignalWeights {
    std::vector<TransferFunction> disturbance;  ///< n_d
    std::vector<TransferFunction> sensor_noise; ///< n_u (one per collocated sensor)
    std::vector<TransferFunction> error;        ///< n_e
    std::vector<TransferFunction> control;      ///< n_u
};

class Weighting {
public:
    virtual ~Weighting() = default;
    /// The weighted generalized plant (2.51)-(2.60), not yet block-diagonalized, with derivatives:
    /// w = [d; n] (n_d + n_y), z = [W_in u; W_er e] (n_u + n_e), the physical modes first
    /// (physical_states = 2 N), `blocks` covering the states in order. The host checks this
    /// (plugin.hpp, "Contract").
    virtual GeneralizedPlant generalized_plant(const ModalPlant& plant) const = 0;
    /// The SISO weight of each channel as this weighting applies it (Fig. 2.8): what `export`
    /// writes and `simulate` draws (and divides out of static control/error weights).
    virtual SignalWeights signal_weights() const = 0;
    /// What a user should know about how the weights were built, one line each (e.g. a filter
    /// fitted to data and its fit error); `validate` and `eval` print them. Empty by default.
    virtual std::vector<std::string> notes() const { return {}; }
};

}  // namespace flexloc
