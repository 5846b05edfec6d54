#include "factory.hpp"

#include "flexloc/plugin.hpp"

namespace {
flexloc::PluginDescriptor describe() {
    flexloc::PluginDescriptor d;
    d.info = {"linear", flexloc::PluginKind::constraints, "1.0", "user linear inequalities A x <= b on the design vector",
              flexloc::constraints::linear_options().specs(), {}, {}};
    d.create_constraints = [](const flexloc::ConstraintSetup& s) { return flexloc::constraints::make_linear(s); };
    return d;
}
}  // namespace

FLEXLOC_PLUGIN(describe)
