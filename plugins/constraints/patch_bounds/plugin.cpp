#include "factory.hpp"

#include "flexloc/plugin.hpp"

namespace {
flexloc::PluginDescriptor describe() {
    flexloc::PluginDescriptor d;
    d.info = {"patch_bounds", flexloc::PluginKind::constraints, "1.0", "bound constraints of PZT patches and point pairs, margin from the edges (thesis Def. 3.4.1)",
              flexloc::constraints::patch_bounds_options().specs(), {}, {}};
    d.create_constraints = [](const flexloc::ConstraintSetup& s) { return flexloc::constraints::make_patch_bounds(s); };
    return d;
}
}  // namespace

FLEXLOC_PLUGIN(describe)
