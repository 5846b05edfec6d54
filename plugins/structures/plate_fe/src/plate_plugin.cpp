#include "flexloc/plugin.hpp"
#include "plate_fe/plate_model.hpp"

namespace {
flexloc::PluginDescriptor describe() {
    flexloc::PluginDescriptor d;
    d.info.name = "plate_fe";
    d.info.kind = flexloc::PluginKind::structure;
    d.info.version = "1.0";
    d.info.description = "Rectangular Kirchhoff plate (ACM elements) with point or PZT pairs, exact sensitivities";
    d.info.parameters = flexloc::fe::plate_options().specs();
    d.info.pair_parameters = flexloc::fe::plate_pair_options().specs();
    d.info.disturbance_parameters = flexloc::fe::plate_disturbance_options().specs();
    d.create_structure = [](const flexloc::StructureSetup& setup) -> std::unique_ptr<flexloc::StructureModel> {
        return std::make_unique<flexloc::fe::PlateModel>(flexloc::fe::plate_config_from(setup));
    };
    return d;
}
}  // namespace

FLEXLOC_PLUGIN(describe)
