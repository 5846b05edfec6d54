// The plugin entry of the rate feedback example: its parameters and factory.
#include "rate_feedback.hpp"

#include <flexloc/plugin.hpp>

namespace {

flexloc::ParameterSpec positive(std::string name, double default_value, std::string unit, std::string description) {
    flexloc::ParameterSpec spec;
    spec.name = std::move(name);
    spec.type = flexloc::ParamType::real;
    spec.default_value = default_value;
    spec.unit = std::move(unit);
    spec.description = std::move(description);
    spec.min = 0.0;
    spec.min_exclusive = true;
    return spec;
}

flexloc::PluginDescriptor describe() {
    return flexloc::controller_plugin<rate_feedback::RateFeedback>(
        "rate_feedback", "1.0", "decentralized first-order rate feedback u = -k / (tau s + 1) rate, per pair",
        {positive("gain", 1.0, "N s/m", "k: force per unit rate"),
         positive("time_constant", 0.01, "s", "tau of the low-pass filter")});
}

}  // namespace

FLEXLOC_PLUGIN(describe)
