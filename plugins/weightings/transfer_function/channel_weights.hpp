// The transfer-function weights of Sec. 2.5 read from a case: the keys of [weights] and of each
// [[disturbance]], their checks, and the SignalWeights they give. The disturbance_spectrum
// plugin builds on the same functions for every weight it does not fit.
#pragma once

#include "flexloc/plugin.hpp"
#include "flexloc/weights.hpp"

#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace flexloc::weightings {

/// [weights] keys of every channel weight but the disturbance's: error (W_er), control (W_in),
/// sensor_noise (W_sn).
struct ChannelWeights {
    TransferFunction error{{1.0}, {1.0}};
    TransferFunction control{{1.0}, {1.0}};
    TransferFunction sensor_noise{{1e-5}, {1.0}};
};
Options<ChannelWeights> channel_weight_options();
/// The [[disturbance]] key `weight` (W_dist of that channel).
struct DisturbanceWeight {
    TransferFunction weight{{1.0}, {1.0}};
};
Options<DisturbanceWeight> disturbance_weight_options();

/// Refuses a weight that cannot be one, as a ConfigError at `set`'s key `name`: a negated weight
/// (same norms as its positive twin, so a slip in the config) and one realize_modal refuses
/// (unstable, improper, repeated poles).
void check_weight(const TransferFunction& weight, const ParameterSet& set, const std::string& name);

/// The weights of a case: `disturbance` (one per [[disturbance]], already checked) and, sized from
/// the start plant's channels, W_er, W_in and W_sn from `channels` (read from setup.parameters,
/// checked here).
SignalWeights channel_weights(const WeightingSetup& setup, const ChannelWeights& channels,
                              std::vector<TransferFunction> disturbance);

/// The descriptor of a weighting plugin (version 1.0) whose weighting `create` makes.
PluginDescriptor weighting_plugin(std::string name, std::string description, std::vector<ParameterSpec> parameters,
                                  std::vector<ParameterSpec> disturbance_parameters,
                                  std::function<std::unique_ptr<Weighting>(const WeightingSetup&)> create);

/// The transfer_function plugin: W_dist from each [[disturbance]] `weight`, the rest as above.
std::unique_ptr<Weighting> make_transfer_function_weighting(const WeightingSetup& setup);
/// Its descriptor (plugin.cpp).
PluginDescriptor transfer_function_plugin();

}  // namespace flexloc::weightings
