// Config keys of beam_fe and their checks (README.md lists them).
#include "fe_common/model_size.hpp"
#include "beam_fe/beam_model.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace flexloc::fe {

namespace {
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

Options<BeamConfig> beam_options() {
    using C = BeamConfig;
    Options<C> o;
    o.real("length", &C::length, "m", "beam length L").above(0.0);
    o.real("E", &C::E, "Pa", "Young's modulus (with thickness and width gives EI unless EI is set)").above(0.0);
    o.real("rho", &C::rho, "kg/m^3", "density (with thickness and width gives rhoA unless rhoA is set)").above(0.0);
    o.real("thickness", &C::thickness, "m", "beam thickness h (also sets the PZT lever arm)").above(0.0);
    o.real("width", &C::width, "m", "beam width b (also the default PZT patch width)").above(0.0);
    o.real("EI", &C::EI, "N m^2", "flexural rigidity; overrides E * width * thickness^3 / 12 when given").above(0.0);
    o.real("rhoA", &C::rhoA, "kg/m", "mass per length; overrides rho * width * thickness when given").above(0.0);
    add_modes_options(o);
    o.integer("elements", &C::elements, "base mesh: elements are at most length / elements long (Sec. 5.2)").at_least(1);
    support_option(o, "left", &C::left, "support at x = 0");
    support_option(o, "right", &C::right, "support at x = L");
    o.include(&C::modal, eigen_solver_options());
    return o;
}

namespace {
Options<BeamPatch> beam_patch_options() {
    using P = BeamPatch;
    Options<P> o;
    o.real("patch_length", &P::length, "m", "patch length").above(0.0);
    o.integer("patch_elements", &P::elements, "elements across the patch, kept as it moves (Sec. 5.4)").at_least(1);
    o.real("patch_width", &P::width, "m", "patch width b_pzt; 0: the beam width").at_least(0.0);
    o.real("patch_E", &P::E, "Pa", "patch Young's modulus").above(0.0);
    add_pzt_options(o);
    return o;
}
}  // namespace

Options<BeamPair> beam_pair_options() {
    Options<BeamPair> o;
    add_pair_type_option(o);
    o.real("position", &BeamPair::position, "m", "point: x of the pair; patch: x of the patch's left end")
        .required()
        .at_least(0.0);
    o.include(&BeamPair::patch, beam_patch_options());
    return o;
}

Options<BeamDisturbance> beam_disturbance_options() {
    Options<BeamDisturbance> o;
    o.real("position", &BeamDisturbance::position, "m", "x of the point disturbance").required().at_least(0.0);
    return o;
}

BeamConfig beam_config_from(const StructureSetup& setup) {
    const ParameterSet& s = setup.structure;
    BeamConfig c = beam_options().read(s);
    if (!s.given("EI")) c.EI = c.E * c.width * std::pow(c.thickness, 3) / 12.0;
    if (!s.given("rhoA")) c.rhoA = c.rho * c.width * c.thickness;

    if (setup.pairs.empty()) throw s.error("plugin", "beam_fe needs at least one [[actuator]] entry", "add an [[actuator]] with a position");
    const Options<BeamPair> pair_options = beam_pair_options();
    for (std::size_t i = 0; i < setup.pairs.size(); ++i) {
        const ParameterSet& p = setup.pairs[i];
        BeamPair pair = pair_options.read(p);
        pair.label = fmt::format("pair{}", i + 1);
        if (pair.is_patch) {
            const BeamPatch& patch = pair.patch;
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
    const Options<BeamDisturbance> disturbance_options = beam_disturbance_options();
    for (std::size_t d = 0; d < setup.disturbances.size(); ++d) {
        const ParameterSet& p = setup.disturbances[d];
        BeamDisturbance dist = disturbance_options.read(p);
        dist.label = fmt::format("d{}", d + 1);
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
