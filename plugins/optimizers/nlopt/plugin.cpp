#include "nlopt_optimizer.hpp"

#include "flexloc/plugin.hpp"

#include <memory>

namespace {
flexloc::PluginDescriptor describe() {
    flexloc::PluginDescriptor d;
    d.info = {"nlopt", flexloc::PluginKind::optimizer, "1.0",
              "NLopt 2.7 (SLSQP, MMA, CCSAQ, COBYLA, ISRES, MLSL); results checked for feasibility",
              flexloc::optim::nlopt_parameters(), {}, {}};
    d.create_optimizer = [](const flexloc::ParameterSet& p) -> std::unique_ptr<flexloc::Optimizer> {
        return std::make_unique<flexloc::optim::NloptOptimizer>(flexloc::optim::nlopt_options(p));
    };
    return d;
}
}  // namespace

FLEXLOC_PLUGIN(describe)
