// Config keys of beam_fe and their checks (README.md lists them).
#include "fe_common/model_size.hpp"
#include "fe_common/parameter_specs.hpp"
#include "beam_fe/beam_model.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace flexloc::fe {

namespace {
using spec::choice;
using spec::integer;
using spec::real;
// The memory estimate of the mesh the config asks for, refused before anything is built when it
// cannot fit (names elements, or the [[actuator]] count when the pairs dominate).
void refuse_oversized_beam(const BeamConfig& c, const StructureSetup& setup) {
    double pins = static_cast<double>(c.disturbances.size());
    for (const BeamPair& pair : c.pairs) pins += pair.is_patch ? pair.patch.elements + 1.0 : 1.0;
    FeModelSize size;
    size.elements = mesh_elements_bound(c.elements, pins);
    size.dofs = 2.0 * (size.elements + 1.0);
    size.element_dofs = 4;
    size.row_entries = 6.0;       // 3 neighbouring nodes x 2 DOFs
    size.factor_bandwidth = 6.0;  // a banded 1-D problem has no fill beyond its band
    size.moving_elements = std::min(size.elements, 2.0 * (c.elements / (pins + 1.0) + 2.0));
    size.pairs = static_cast<double>(c.pairs.size());
    size.design_size = size.pairs;
    size.observations = 2.0 * size.pairs + static_cast<double>(c.disturbances.size());
    size.modes = c.modes;
    size.dense = c.modal.path == EigenPath::dense || (c.modal.path == EigenPath::automatic && size.dofs <= c.modal.dense_limit);
    const std::string what = fmt::format("a mesh of up to {}", size.describe());
    require_fe_model_fits(size, setup, what, "position",
                          "use fewer [[actuator]] entries (each adds mesh nodes and a design variable)", "elements",
                          "use fewer elements, fewer modes, or eigen_solver = \"sparse\"");
}

}  // namespace

std::vector<ParameterSpec> beam_parameters() {
    return {
        real("length", 1.0, "m", "beam length L", 0.0, true),
        real("E", 1.0, "Pa", "Young's modulus (with thickness and width gives EI unless EI is set)", 0.0, true),
        real("rho", 1.0, "kg/m^3", "density (with thickness and width gives rhoA unless rhoA is set)", 0.0, true),
        real("thickness", 0.01, "m", "beam thickness h (also sets the PZT lever arm)", 0.0, true),
        real("width", 0.01, "m", "beam width b (also the default PZT patch width)", 0.0, true),
        real("EI", 1.0, "N m^2", "flexural rigidity; overrides E * width * thickness^3 / 12 when given", 0.0, true),
        real("rhoA", 1.0, "kg/m", "mass per length; overrides rho * width * thickness when given", 0.0, true),
        integer("modes", 10, "number of modes N kept in the modal plant", 1),
        real("damping", 0.001, "", "modal damping ratio zeta of every mode", 0.0, true),
        integer("elements", 10, "base mesh: elements are at most length / elements long (Sec. 5.2)", 1),
        spec::support("left", "support at x = 0"),
        spec::support("right", "support at x = L"),
        choice("eigen_solver", "auto", "auto: dense up to dense_limit DOFs, else sparse shift-invert (Spectra)",
               {"auto", "dense", "sparse"}),
        integer("dense_limit", 100, "largest model (free DOFs) the auto eigen solver treats densely", 1),
    };
}

std::vector<ParameterSpec> beam_pair_parameters() {
    return {
        choice("type", "point", "point force/rate sensor, or a PZT patch pair (actuator on top, sensor below)",
               {"point", "patch"}),
        real("position", std::monostate{}, "m", "point: x of the pair; patch: x of the patch's left end", 0.0),
        real("patch_length", 0.1, "m", "patch length", 0.0, true),
        integer("patch_elements", 2, "elements across the patch, kept as it moves (Sec. 5.4)", 1),
        real("patch_thickness", 0.002, "m", "patch thickness h_p", 0.0, true),
        real("patch_width", 0.0, "m", "patch width b_pzt; 0: the beam width", 0.0),
        real("patch_E", 6.3e9, "Pa", "patch Young's modulus", 0.0, true),
        real("patch_rho", 7500.0, "kg/m^3", "patch density", 0.0, true),
        real("e31", -12.0, "C/m^2", "piezoelectric coupling e31"),
        real("eps33", 0.7, "F/m", "permittivity eps33", 0.0, true),
        real("lever_arm", 0.0, "m",
             "lever arm of the PZT moment, multiplies K_uphi only (the thesis omits it: 1 reproduces it); "
             "0: (thickness + patch_thickness) / 2",
             0.0),
    };
}

std::vector<ParameterSpec> beam_disturbance_parameters() {
    return {real("position", std::monostate{}, "m", "x of the point disturbance", 0.0)};
}

BeamConfig beam_config_from(const StructureSetup& setup) {
    const ParameterSet& s = setup.structure;
    BeamConfig c;
    c.length = s.real("length");
    c.thickness = s.real("thickness");
    c.width = s.real("width");
    c.EI = s.given("EI") ? s.real("EI") : s.real("E") * c.width * std::pow(c.thickness, 3) / 12.0;
    c.rhoA = s.given("rhoA") ? s.real("rhoA") : s.real("rho") * c.width * c.thickness;
    c.modes = s.integer_as_int("modes");
    c.damping = s.real("damping");
    c.elements = s.integer_as_int("elements");
    c.left = support_from(s.string("left"));
    c.right = support_from(s.string("right"));
    const std::string& solver = s.string("eigen_solver");
    c.modal.path = solver == "dense" ? EigenPath::dense : solver == "sparse" ? EigenPath::sparse : EigenPath::automatic;
    c.modal.dense_limit = s.integer_as_int("dense_limit");

    if (setup.pairs.empty()) throw s.error("plugin", "beam_fe needs at least one [[actuator]] entry", "add an [[actuator]] with a position");
    for (std::size_t i = 0; i < setup.pairs.size(); ++i) {
        const ParameterSet& p = setup.pairs[i];
        BeamPair pair;
        pair.label = fmt::format("pair{}", i + 1);
        pair.position = p.real("position");
        pair.is_patch = p.string("type") == "patch";
        if (pair.is_patch) {
            BeamPatch& patch = pair.patch;
            patch.length = p.real("patch_length");
            patch.elements = p.integer_as_int("patch_elements");
            patch.thickness = p.real("patch_thickness");
            patch.width = p.real("patch_width");
            patch.E = p.real("patch_E");
            patch.rho = p.real("patch_rho");
            patch.e31 = p.real("e31");
            patch.eps33 = p.real("eps33");
            patch.lever_arm = p.real("lever_arm");
            if (patch.length >= c.length)
                throw p.error("patch_length", fmt::format("patch of {} m does not fit on a {} m beam", patch.length, c.length),
                              "use a patch shorter than structure.length");
            if (pair.position + patch.length > c.length)
                throw p.error("position",
                              fmt::format("patch [{}, {}] m reaches beyond the beam end at {} m", pair.position,
                                          pair.position + patch.length, c.length),
                              fmt::format("use a position in [0, {}]", c.length - patch.length));
        } else if (pair.position > c.length) {
            throw p.error("position", fmt::format("pair at {} m lies outside the beam [0, {}] m", pair.position, c.length),
                          fmt::format("use a position in [0, {}]", c.length));
        }
        c.pairs.push_back(pair);
    }
    for (std::size_t d = 0; d < setup.disturbances.size(); ++d) {
        const ParameterSet& p = setup.disturbances[d];
        BeamDisturbance dist{fmt::format("d{}", d + 1), p.real("position")};
        if (dist.position > c.length)
            throw p.error("position", fmt::format("disturbance at {} m lies outside the beam [0, {}] m", dist.position, c.length),
                          fmt::format("use a position in [0, {}]", c.length));
        for (const BeamPair& pair : c.pairs) {
            if (!pair.is_patch) continue;
            for (double edge : {pair.position, pair.position + pair.patch.length})
                if (std::abs(dist.position - edge) <= 1e-9 * c.length)
                    throw p.error("position",
                                  fmt::format("disturbance at {} m lies exactly on an edge of {}'s patch: the node "
                                              "would both stay and move with the patch",
                                              dist.position, pair.label),
                                  "move the disturbance or the patch");
        }
        c.disturbances.push_back(dist);
    }
    // Enough DOFs for the requested modes at the start design?
    refuse_oversized_beam(c, setup);
    const BeamModel probe(c);
    const int dofs = probe.free_dofs(probe.initial_design());
    if (dofs < c.modes)
        throw s.error("modes", fmt::format("{} modes requested but the mesh has only {} free DOFs", c.modes, dofs),
                      fmt::format("use at most {} modes or more elements", dofs));
    return c;
}

}  // namespace flexloc::fe
