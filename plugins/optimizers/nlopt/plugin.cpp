#include "nlopt_optimizer.hpp"

#include "flexloc/plugin.hpp"

namespace {
flexloc::PluginDescriptor describe() {
    return flexloc::optimizer_plugin<flexloc::optim::NloptOptimizer>(
        "nlopt", "1.0",
        "NLopt 2.7 (SLSQP, MMA, CCSAQ, COBYLA, ISRES, MLSL); results checked for feasibility",
        flexloc::optim::nlopt_options());
}
}  // namespace

FLEXLOC_PLUGIN(describe)
