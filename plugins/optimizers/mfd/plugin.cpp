#include "mfd.hpp"

#include "flexloc/plugin.hpp"

namespace {
flexloc::PluginDescriptor describe() {
    return flexloc::optimizer_plugin<flexloc::optim::Mfd>(
        "mfd", "1.0",
        "Zoutendijk's method of feasible directions, direction LP by GLPK (thesis Sec. 3.2.2, 3.5)",
        flexloc::optim::mfd_options());
}
}  // namespace

FLEXLOC_PLUGIN(describe)
