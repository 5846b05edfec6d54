#include "beam_modal.hpp"

namespace {
flexloc::PluginDescriptor describe() {
    flexloc::PluginDescriptor d;
    d.info = flexloc::beam_modal::plugin_info();
    d.create_structure = [](const flexloc::StructureSetup& setup) {
        return std::make_unique<flexloc::beam_modal::BeamModal>(flexloc::beam_modal::spec_from_setup(setup));
    };
    return d;
}
}  // namespace

FLEXLOC_PLUGIN(describe)
