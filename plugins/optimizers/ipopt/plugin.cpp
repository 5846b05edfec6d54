#include "ipopt_optimizer.hpp"

#include "flexloc/plugin.hpp"

#include <memory>

namespace {
flexloc::PluginDescriptor describe() {
    flexloc::PluginDescriptor d;
    d.info = {"ipopt", flexloc::PluginKind::optimizer, "1.0",
              "Ipopt 3.11 interior point, limited-memory Hessian; conditional constraints fixed at the start branch",
              flexloc::optim::ipopt_parameters(), {}, {}};
    d.create_optimizer = [](const flexloc::ParameterSet& p) -> std::unique_ptr<flexloc::Optimizer> {
        return std::make_unique<flexloc::optim::IpoptOptimizer>(flexloc::optim::ipopt_options(p));
    };
    return d;
}
}  // namespace

FLEXLOC_PLUGIN(describe)
