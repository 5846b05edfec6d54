#include "factory.hpp"

#include "flexloc/plugin.hpp"

namespace {
flexloc::PluginDescriptor describe() {
    flexloc::PluginDescriptor d;
    d.info = {"patch_overlap", flexloc::PluginKind::constraints, "1.0", "third-type conditional constraints: patches do not overlap (thesis Def. 3.4.4)",
              flexloc::constraints::patch_overlap_options().specs(), {}, {}};
    d.create_constraints = [](const flexloc::ConstraintSetup& s) { return flexloc::constraints::make_patch_overlap(s); };
    return d;
}
}  // namespace

FLEXLOC_PLUGIN(describe)
