#include "factory.hpp"

#include "flexloc/plugin.hpp"

namespace {
flexloc::PluginDescriptor describe() {
    flexloc::PluginDescriptor d;
    d.info = {"patch_spacing", flexloc::PluginKind::constraints, "1.0", "second-type conditional constraints: gap between separated patches (thesis Def. 3.4.3)",
              flexloc::constraints::patch_spacing_options().specs(), {}, {}};
    d.create_constraints = [](const flexloc::ConstraintSetup& s) { return flexloc::constraints::make_patch_spacing(s); };
    return d;
}
}  // namespace

FLEXLOC_PLUGIN(describe)
