#include "mfd.hpp"

#include "flexloc/plugin.hpp"

#include <memory>

namespace {
flexloc::PluginDescriptor describe() {
    flexloc::PluginDescriptor d;
    d.info = {"mfd", flexloc::PluginKind::optimizer, "1.0",
              "Zoutendijk's method of feasible directions, direction LP by GLPK (thesis Sec. 3.2.2, 3.5)",
              flexloc::optim::mfd_parameters(), {}, {}};
    d.create_optimizer = [](const flexloc::ParameterSet& p) -> std::unique_ptr<flexloc::Optimizer> {
        return std::make_unique<flexloc::optim::Mfd>(flexloc::optim::mfd_options(p));
    };
    return d;
}
}  // namespace

FLEXLOC_PLUGIN(describe)
