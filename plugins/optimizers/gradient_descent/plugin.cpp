#include "gradient_descent.hpp"

#include "flexloc/plugin.hpp"

namespace {
flexloc::PluginDescriptor describe() {
    return flexloc::optimizer_plugin<flexloc::optim::GradientDescent>(
        "gradient_descent", "1.0",
        "normalized steepest descent with backtracking line search, box bounds kept (thesis Sec. 3.2-3.3)",
        flexloc::optim::gradient_descent_options());
}
}  // namespace

FLEXLOC_PLUGIN(describe)
