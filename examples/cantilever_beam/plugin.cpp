// The plugin entry of the cantilever example: its parameters and factory.
#include "cantilever_beam.hpp"

#include <flexloc/plugin.hpp>

namespace {

flexloc::ParameterSpec real(std::string name, flexloc::ParameterValue default_value, std::string unit,
                            std::string description) {
    flexloc::ParameterSpec spec;
    spec.name = std::move(name);
    spec.type = flexloc::ParamType::real;
    spec.default_value = std::move(default_value);
    spec.unit = std::move(unit);
    spec.description = std::move(description);
    spec.min = 0.0;
    spec.min_exclusive = true;
    return spec;
}

flexloc::ParameterSpec count(std::string name, long long default_value, double max, std::string description) {
    flexloc::ParameterSpec spec;
    spec.name = std::move(name);
    spec.type = flexloc::ParamType::integer;
    spec.default_value = default_value;
    spec.description = std::move(description);
    spec.min = 1.0;
    spec.max = max;
    return spec;
}

flexloc::PluginDescriptor describe() {
    flexloc::PluginDescriptor d;
    d.info.name = "cantilever_beam";
    d.info.kind = flexloc::PluginKind::structure;
    d.info.version = "1.0";
    d.info.description = "clamped-free Euler-Bernoulli beam by assumed modes (polynomial Ritz basis), point pairs";
    flexloc::ParameterSpec damping = real("damping", 0.01, "", "modal damping ratio zeta of every mode");
    d.info.parameters = {
        real("length", 1.0, "m", "beam length L"),
        real("EI", 1.0, "N m^2", "bending stiffness"),
        real("rhoA", 1.0, "kg/m", "mass per unit length"),
        damping,
        count("modes", 4, 12, "modes kept"),
        // Monomials xi^2..xi^(basis+1) grow ill-conditioned beyond about 12.
        count("basis", 8, 12, "Ritz functions (>= modes)"),
    };
    flexloc::ParameterSpec position = real("position", {}, "m", "distance from the clamp, in [0, L]");
    position.min_exclusive = false;
    d.info.pair_parameters = {position};
    d.info.disturbance_parameters = {position};
    d.create_structure = [](const flexloc::StructureSetup& setup) {
        return std::make_unique<cantilever::CantileverBeam>(cantilever::spec_from_setup(setup));
    };
    return d;
}

}  // namespace

FLEXLOC_PLUGIN(describe)
