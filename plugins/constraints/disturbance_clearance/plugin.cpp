#include "factory.hpp"

#include "flexloc/plugin.hpp"

namespace {
flexloc::PluginDescriptor describe() {
    flexloc::PluginDescriptor d;
    d.info = {"disturbance_clearance", flexloc::PluginKind::constraints, "1.0", "first-type conditional constraints: disturbances away from patch edges (thesis Def. 3.4.2)",
              flexloc::constraints::disturbance_clearance_options().specs(), {}, {}};
    d.create_constraints = [](const flexloc::ConstraintSetup& s) { return flexloc::constraints::make_disturbance_clearance(s); };
    return d;
}
}  // namespace

FLEXLOC_PLUGIN(describe)
