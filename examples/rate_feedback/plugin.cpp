// The plugin entry of the rate feedback example: its options and factory.
#include "rate_feedback.hpp"

#include <flexloc/plugin.hpp>

namespace {

flexloc::PluginDescriptor describe() {
    using rate_feedback::Parameters;
    flexloc::Options<Parameters> o;  // each key bound to the member it fills; defaults from Parameters{}
    o.real("gain", &Parameters::gain, "N s/m", "k: force per unit rate").above(0.0);
    o.real("time_constant", &Parameters::time_constant, "s", "tau of the low-pass filter").above(0.0);
    return flexloc::controller_plugin<rate_feedback::RateFeedback>(
        "rate_feedback", "1.0", "decentralized first-order rate feedback u = -k / (tau s + 1) rate, per pair", o);
}

}  // namespace

FLEXLOC_PLUGIN(describe)
