#include "ipopt_optimizer.hpp"

#include "flexloc/plugin.hpp"

namespace {
flexloc::PluginDescriptor describe() {
    return flexloc::optimizer_plugin<flexloc::optim::IpoptOptimizer>(
        "ipopt", "1.0",
        "Ipopt 3.11 interior point, limited-memory Hessian; conditional constraints fixed at the start branch",
        flexloc::optim::ipopt_options());
}
}  // namespace

FLEXLOC_PLUGIN(describe)
