// Config keys of plate_fe and their checks (README.md lists them).
#include "fe_common/model_size.hpp"
#include "plate_fe/plate_model.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace flexloc::fe {

namespace {
// The memory estimate of the mesh the config asks for, refused before anything is built when it
// cannot fit (names elements_x/elements_y, or the [[actuator]] count when the pairs dominate).
void refuse_oversized_plate(const PlateConfig& c, const StructureSetup& setup) {
    double pins_x = static_cast<double>(c.disturbances.size()), pins_y = pins_x;
    for (const PlatePair& pair : c.pairs) {
        pins_x += pair.is_patch ? pair.patch.elements_x + 1.0 : 1.0;
        pins_y += pair.is_patch ? pair.patch.elements_y + 1.0 : 1.0;
    }
    const double ex = mesh_elements_bound(c.elements_x, pins_x), ey = mesh_elements_bound(c.elements_y, pins_y);
    FeModelSize size;
    size.elements = ex * ey;
    size.dofs = 3.0 * (ex + 1.0) * (ey + 1.0);
    size.element_dofs = 12;
    size.row_entries = 27.0;  // 9 neighbouring nodes x 3 DOFs
    // A fill-reducing ordering keeps a 2-D grid's factor near n log n; never above the band of
    // the shorter side.
    size.factor_bandwidth = std::min(3.0 * std::min(ex, ey) + 27.0, 3.0 * 8.0 * std::log2(size.dofs + 2.0) + 27.0);
    // One design variable stretches the elements of the two spans beside its pins, across the plate.
    size.moving_elements = std::min(size.elements, std::max(2.0 * (c.elements_x / (pins_x + 1.0) + 2.0) * ey,
                                                            2.0 * (c.elements_y / (pins_y + 1.0) + 2.0) * ex));
    size.pairs = static_cast<double>(c.pairs.size());
    size.design_size = 2.0 * size.pairs;
    size.observations = 2.0 * size.pairs + static_cast<double>(c.disturbances.size());
    size.modes = c.modes;
    size.dense = c.modal.path == EigenPath::dense || (c.modal.path == EigenPath::automatic && size.dofs <= c.modal.dense_limit);
    const std::string what = fmt::format("a mesh of up to {} x {} elements: {}", ex, ey, size.describe());
    require_fe_model_fits(size, setup, what, "x",
                          "use fewer [[actuator]] entries (each adds mesh lines and design variables)",
                          c.elements_x >= c.elements_y ? "elements_x" : "elements_y",
                          "use fewer elements (the memory grows with elements_x * elements_y), fewer modes, or "
                          "eigen_solver = \"sparse\"");
}

}  // namespace

Options<PlateConfig> plate_options() {
    using C = PlateConfig;
    Options<C> o;
    o.real("length_x", &C::length_x, "m", "plate side L_x").above(0.0);
    o.real("length_y", &C::length_y, "m", "plate side L_y").above(0.0);
    o.real("thickness", &C::thickness, "m", "plate thickness h").above(0.0);
    o.real("E", &C::E, "Pa", "Young's modulus").above(0.0);
    o.real("rho", &C::rho, "kg/m^3", "density").above(0.0);
    o.real("nu", &C::nu, "", "Poisson's ratio").in_open(-1.0, 0.5);
    add_modes_options(o);
    o.integer("elements_x", &C::elements_x, "base mesh: element sides along x at most length_x / elements_x").at_least(1);
    o.integer("elements_y", &C::elements_y, "base mesh: element sides along y at most length_y / elements_y").at_least(1);
    support_option(o, "left", &C::left, "support of the edge x = 0");
    support_option(o, "right", &C::right, "support of the edge x = L_x");
    support_option(o, "bottom", &C::bottom, "support of the edge y = 0");
    support_option(o, "top", &C::top, "support of the edge y = L_y");
    Options<ModalOptions> modal = eigen_solver_options();
    modal.choice("repeated_modes", &ModalOptions::repeated,
                 {{"refuse", RepeatedModes::refuse}, {"degenerate_pair", RepeatedModes::degenerate_pair}},
                 "(nearly) repeated frequencies with derivatives: refuse (say why), or degenerate_pair (exact for a J "
                 "invariant to rotations of the repeated modes, e.g. coprime_exact; see plate_fe README)");
    o.include(&C::modal, modal);
    return o;
}

namespace {
Options<PlatePatch> plate_patch_options() {
    using P = PlatePatch;
    Options<P> o;
    o.real("patch_length_x", &P::length_x, "m", "patch side along x (2a of Table 6.10)").above(0.0);
    o.real("patch_length_y", &P::length_y, "m", "patch side along y (2b of Table 6.10)").above(0.0);
    o.integer("patch_elements_x", &P::elements_x, "elements across the patch along x, kept as it moves (Sec. 5.4)")
        .at_least(1);
    o.integer("patch_elements_y", &P::elements_y, "elements across the patch along y").at_least(1);
    o.real("c11", &P::c11, "Pa", "patch elastic constant c11").above(0.0);
    o.real("c12", &P::c12, "Pa", "patch elastic constant c12");
    o.real("c22", &P::c22, "Pa", "patch elastic constant c22").above(0.0);
    o.real("c66", &P::c66, "Pa", "patch elastic constant c66").above(0.0);
    o.real("e32", &P::e32, "C/m^2", "piezoelectric coupling e32");
    add_pzt_options(o);
    return o;
}
}  // namespace

Options<PlatePair> plate_pair_options() {
    Options<PlatePair> o;
    add_pair_type_option(o);
    o.real("x", &PlatePair::x, "m", "point: x of the pair; patch: x of its lower-left corner").required().at_least(0.0);
    o.real("y", &PlatePair::y, "m", "point: y of the pair; patch: y of its lower-left corner").required().at_least(0.0);
    o.include(&PlatePair::patch, plate_patch_options());
    return o;
}

Options<PlateDisturbance> plate_disturbance_options() {
    Options<PlateDisturbance> o;
    o.real("x", &PlateDisturbance::x, "m", "x of the point disturbance").required().at_least(0.0);
    o.real("y", &PlateDisturbance::y, "m", "y of the point disturbance").required().at_least(0.0);
    return o;
}

PlateConfig plate_config_from(const StructureSetup& setup) {
    const ParameterSet& s = setup.structure;
    PlateConfig c = plate_options().read(s);

    if (setup.pairs.empty())
        throw s.error("plugin", "plate_fe needs at least one [[actuator]] entry", "add an [[actuator]] with x and y");
    const Options<PlatePair> pair_options = plate_pair_options();
    for (std::size_t i = 0; i < setup.pairs.size(); ++i) {
        const ParameterSet& p = setup.pairs[i];
        PlatePair pair = pair_options.read(p);
        pair.label = fmt::format("pair{}", i + 1);
        double wx = 0.0, wy = 0.0;
        if (pair.is_patch) {
            const PlatePatch& q = pair.patch;
            if (q.length_x >= c.length_x || q.length_y >= c.length_y)
                throw p.error(q.length_x >= c.length_x ? "patch_length_x" : "patch_length_y",
                              fmt::format("patch of {} x {} m does not fit on the {} x {} m plate", q.length_x,
                                          q.length_y, c.length_x, c.length_y),
                              "use a patch smaller than the plate");
            wx = q.length_x;
            wy = q.length_y;
        }
        for (const char* key : {"x", "y"}) {
            const bool is_x = key[0] == 'x';
            const double v = is_x ? pair.x : pair.y, w = is_x ? wx : wy, L = is_x ? c.length_x : c.length_y;
            if (v + w > L)
                throw p.error(key,
                              fmt::format("{} {} = {} m{} lies outside the plate (length {} m)",
                                          pair.is_patch ? "patch corner" : "pair", key, v,
                                          pair.is_patch ? fmt::format(" (patch to {} m)", v + w) : "", L),
                              fmt::format("use {} in [0, {}]", key, L - w));
        }
        c.pairs.push_back(pair);
    }
    const Options<PlateDisturbance> disturbance_options = plate_disturbance_options();
    for (std::size_t d = 0; d < setup.disturbances.size(); ++d) {
        const ParameterSet& p = setup.disturbances[d];
        PlateDisturbance dist = disturbance_options.read(p);
        dist.label = fmt::format("d{}", d + 1);
        if (dist.x > c.length_x) throw p.error("x", fmt::format("disturbance x = {} m lies outside the plate", dist.x), fmt::format("use x in [0, {}]", c.length_x));
        if (dist.y > c.length_y) throw p.error("y", fmt::format("disturbance y = {} m lies outside the plate", dist.y), fmt::format("use y in [0, {}]", c.length_y));
        for (const PlatePair& pair : c.pairs) {
            if (!pair.is_patch) continue;
            const bool inside_x = dist.x >= pair.x - 1e-9 * c.length_x && dist.x <= pair.x + pair.patch.length_x + 1e-9 * c.length_x;
            const bool inside_y = dist.y >= pair.y - 1e-9 * c.length_y && dist.y <= pair.y + pair.patch.length_y + 1e-9 * c.length_y;
            auto on = [&](double v, double a, double w, double L) {
                return std::abs(v - a) <= 1e-9 * L || std::abs(v - a - w) <= 1e-9 * L;
            };
            const bool edge_x = on(dist.x, pair.x, pair.patch.length_x, c.length_x) && inside_y;
            const bool edge_y = on(dist.y, pair.y, pair.patch.length_y, c.length_y) && inside_x;
            if (edge_x || edge_y)
                throw p.error(edge_x ? "x" : "y",
                              fmt::format("disturbance at ({}, {}) m lies exactly on an edge of {}'s patch: its mesh "
                                          "line would both stay and move with the patch",
                                          dist.x, dist.y, pair.label),
                              "move the disturbance or the patch");
        }
        c.disturbances.push_back(dist);
    }
    refuse_oversized_plate(c, setup);
    const PlateModel probe(c);
    const int dofs = probe.free_dofs(probe.initial_design());
    if (dofs < c.modes)
        throw s.error("modes", fmt::format("{} modes requested but the mesh has only {} free DOFs", c.modes, dofs),
                      fmt::format("use at most {} modes or a finer mesh", dofs));
    return c;
}

}  // namespace flexloc::fe
