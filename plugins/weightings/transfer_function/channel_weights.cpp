#include "channel_weights.hpp"

#include "flexloc/errors.hpp"
#include "flexloc/modal.hpp"

#include <fmt/format.h>

#include <algorithm>

namespace flexloc::weightings {

Options<ChannelWeights> channel_weight_options() {
    Options<ChannelWeights> o;
    o.transfer_function("error", &ChannelWeights::error, "",
                        "W_er: weight of every performance output (number or {num, den})");
    o.transfer_function("control", &ChannelWeights::control, "",
                        "W_in: weight of every control input (number or {num, den})");
    o.transfer_function("sensor_noise", &ChannelWeights::sensor_noise, "",
                        "W_sn: weight of every sensor noise (number or {num, den}); nonzero keeps D21 full rank");
    return o;
}

Options<DisturbanceWeight> disturbance_weight_options() {
    Options<DisturbanceWeight> o;
    o.transfer_function("weight", &DisturbanceWeight::weight, "",
                        "W_dist of this disturbance channel (number or {num = [...], den = [...]})");
    return o;
}

void check_weight(const TransferFunction& tf, const ParameterSet& set, const std::string& name) {
    // A weight sizes a signal; a negated one (every coefficient of num of the opposite sign to
    // den's leading one, e.g. error = -1) gives the same norms as its positive twin, so it is a
    // slip in the config rather than a different case.
    const double den_sign = tf.den.front() > 0.0 ? 1.0 : -1.0;
    const bool any_negative = std::any_of(tf.num.begin(), tf.num.end(), [&](double v) { return den_sign * v < 0.0; });
    const bool any_positive = std::any_of(tf.num.begin(), tf.num.end(), [&](double v) { return den_sign * v > 0.0; });
    if (any_negative && !any_positive)
        throw set.error(name, "the weight is negative; a weight sizes a signal, and its sign would not change J",
                        "write it positive (e.g. error = 1 rather than -1)");
    try {
        realize_modal(tf);
    } catch (const NumericalError& e) {
        throw set.error(name, e.what(), "give a stable, proper transfer function with distinct poles");
    }
}

SignalWeights channel_weights(const WeightingSetup& setup, const ChannelWeights& channels,
                              std::vector<TransferFunction> disturbance) {
    const ParameterSet& ws = setup.parameters;
    check_weight(channels.error, ws, "error");
    check_weight(channels.control, ws, "control");
    check_weight(channels.sensor_noise, ws, "sensor_noise");
    SignalWeights w;
    w.disturbance = std::move(disturbance);
    w.error.assign(setup.start.error_output.value.rows(), channels.error);
    w.control.assign(setup.start.control_input.value.cols(), channels.control);
    w.sensor_noise.assign(setup.start.sensor_output.value.rows(), channels.sensor_noise);
    return w;
}

PluginDescriptor weighting_plugin(std::string name, std::string description, std::vector<ParameterSpec> parameters,
                                  std::vector<ParameterSpec> disturbance_parameters,
                                  std::function<std::unique_ptr<Weighting>(const WeightingSetup&)> create) {
    PluginDescriptor d;
    d.info = {std::move(name), PluginKind::weighting, "1.0", std::move(description), std::move(parameters), {},
              std::move(disturbance_parameters)};
    d.create_weighting = std::move(create);
    return d;
}

std::unique_ptr<Weighting> make_transfer_function_weighting(const WeightingSetup& setup) {
    std::vector<TransferFunction> disturbance;
    const Options<DisturbanceWeight> entry_options = disturbance_weight_options();
    for (const ParameterSet& entry : setup.disturbances) {
        disturbance.push_back(entry_options.read(entry).weight);
        check_weight(disturbance.back(), entry, "weight");
    }
    const ChannelWeights channels = channel_weight_options().read(setup.parameters);
    return std::make_unique<TransferFunctionWeighting>(channel_weights(setup, channels, std::move(disturbance)));
}

PluginDescriptor transfer_function_plugin() {
    return weighting_plugin("transfer_function",
                            "SISO transfer-function weights per channel (Sec. 2.5, Fig. 2.8): W_dist per [[disturbance]], "
                            "W_er, W_in and W_sn in [weights]",
                            channel_weight_options().specs(), disturbance_weight_options().specs(),
                            make_transfer_function_weighting);
}

}  // namespace flexloc::weightings
