// The plugin entry of the cantilever example: its options and factory.
#include "cantilever_beam.hpp"

#include <flexloc/plugin.hpp>

namespace {

flexloc::PluginDescriptor describe() {
    flexloc::PluginDescriptor d;
    d.info.name = "cantilever_beam";
    d.info.kind = flexloc::PluginKind::structure;
    d.info.version = "1.0";
    d.info.description = "clamped-free Euler-Bernoulli beam by assumed modes (polynomial Ritz basis), point pairs";
    d.info.parameters = cantilever::spec_options().specs();
    d.info.pair_parameters = cantilever::point_options().specs();
    d.info.disturbance_parameters = d.info.pair_parameters;
    d.create_structure = [](const flexloc::StructureSetup& setup) {
        return std::make_unique<cantilever::CantileverBeam>(cantilever::spec_from_setup(setup));
    };
    return d;
}

}  // namespace

FLEXLOC_PLUGIN(describe)
