#include "beam_fe/beam_model.hpp"
#include "flexloc/plugin.hpp"

namespace {
flexloc::PluginDescriptor describe() {
    flexloc::PluginDescriptor d;
    d.info.name = "beam_fe";
    d.info.kind = flexloc::PluginKind::structure;
    d.info.version = "1.0";
    d.info.description =
        "Euler-Bernoulli finite-element beam (Hermite elements) with point or PZT pairs, exact sensitivities";
    d.info.parameters = flexloc::fe::beam_options().specs();
    d.info.pair_parameters = flexloc::fe::beam_pair_options().specs();
    d.info.disturbance_parameters = flexloc::fe::beam_disturbance_options().specs();
    d.create_structure = [](const flexloc::StructureSetup& setup) -> std::unique_ptr<flexloc::StructureModel> {
        return std::make_unique<flexloc::fe::BeamModel>(flexloc::fe::beam_config_from(setup));
    };
    return d;
}
}  // namespace

FLEXLOC_PLUGIN(describe)
