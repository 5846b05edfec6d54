#include "gradient_descent.hpp"

#include "flexloc/plugin.hpp"

#include <memory>

namespace {
flexloc::PluginDescriptor describe() {
    flexloc::PluginDescriptor d;
    d.info = {"gradient_descent", flexloc::PluginKind::optimizer, "1.0",
              "normalized steepest descent with backtracking line search, box bounds kept (thesis Sec. 3.2-3.3)",
              flexloc::optim::gradient_descent_parameters(), {}, {}};
    d.create_optimizer = [](const flexloc::ParameterSet& p) -> std::unique_ptr<flexloc::Optimizer> {
        return std::make_unique<flexloc::optim::GradientDescent>(flexloc::optim::gradient_descent_options(p));
    };
    return d;
}
}  // namespace

FLEXLOC_PLUGIN(describe)
