// Config keys of plate_fe and their checks (README.md lists them).
#include "fe_common/model_size.hpp"
#include "fe_common/parameter_specs.hpp"
#include "plate_fe/plate_model.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace flexloc::fe {

namespace {
using spec::choice;
using spec::integer;
using spec::real;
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

std::vector<ParameterSpec> plate_parameters() {
    return {
        real("length_x", 2.4, "m", "plate side L_x", 0.0, true),
        real("length_y", 2.4, "m", "plate side L_y", 0.0, true),
        real("thickness", 0.005, "m", "plate thickness h", 0.0, true),
        real("E", 21e10, "Pa", "Young's modulus", 0.0, true),
        real("rho", 7800.0, "kg/m^3", "density", 0.0, true),
        real("nu", 0.3, "", "Poisson's ratio, in (-1, 0.5)", -1.0, true),
        integer("modes", 10, "number of modes N kept in the modal plant", 1),
        real("damping", 0.001, "", "modal damping ratio zeta of every mode", 0.0, true),
        integer("elements_x", 8, "base mesh: element sides along x at most length_x / elements_x", 1),
        integer("elements_y", 8, "base mesh: element sides along y at most length_y / elements_y", 1),
        spec::support("left", "support of the edge x = 0"),
        spec::support("right", "support of the edge x = L_x"),
        spec::support("bottom", "support of the edge y = 0"),
        spec::support("top", "support of the edge y = L_y"),
        choice("eigen_solver", "auto", "auto: dense up to dense_limit DOFs, else sparse shift-invert (Spectra)",
               {"auto", "dense", "sparse"}),
        integer("dense_limit", 100, "largest model (free DOFs) the auto eigen solver treats densely", 1),
        choice("repeated_modes", "refuse",
               "(nearly) repeated frequencies with derivatives: refuse (say why), or degenerate_pair (exact for a J "
               "invariant to rotations of the repeated modes, e.g. coprime_exact; see plate_fe README)",
               {"refuse", "degenerate_pair"}),
    };
}

std::vector<ParameterSpec> plate_pair_parameters() {
    return {
        choice("type", "point", "point force/rate sensor, or a PZT patch pair (actuator on top, sensor below)",
               {"point", "patch"}),
        real("x", std::monostate{}, "m", "point: x of the pair; patch: x of its lower-left corner", 0.0),
        real("y", std::monostate{}, "m", "point: y of the pair; patch: y of its lower-left corner", 0.0),
        real("patch_length_x", 0.24, "m", "patch side along x (2a of Table 6.10)", 0.0, true),
        real("patch_length_y", 0.24, "m", "patch side along y (2b of Table 6.10)", 0.0, true),
        integer("patch_elements_x", 2, "elements across the patch along x, kept as it moves (Sec. 5.4)", 1),
        integer("patch_elements_y", 2, "elements across the patch along y", 1),
        real("patch_thickness", 0.003, "m", "patch thickness h_p", 0.0, true),
        real("patch_rho", 7500.0, "kg/m^3", "patch density", 0.0, true),
        real("c11", 1.4e11, "Pa", "patch elastic constant c11", 0.0, true),
        real("c12", 7.8e10, "Pa", "patch elastic constant c12"),
        real("c22", 1.4e11, "Pa", "patch elastic constant c22", 0.0, true),
        real("c66", 3.9e9, "Pa", "patch elastic constant c66", 0.0, true),
        real("e31", -5.2, "C/m^2", "piezoelectric coupling e31"),
        real("e32", 5.2, "C/m^2", "piezoelectric coupling e32"),
        real("eps33", 0.75, "F/m", "permittivity eps33", 0.0, true),
        real("lever_arm", 0.0, "m",
             "lever arm of the PZT moment, multiplies K_uphi only (the thesis omits it: 1 reproduces it); "
             "0: (thickness + patch_thickness) / 2",
             0.0),
    };
}

std::vector<ParameterSpec> plate_disturbance_parameters() {
    return {real("x", std::monostate{}, "m", "x of the point disturbance", 0.0),
            real("y", std::monostate{}, "m", "y of the point disturbance", 0.0)};
}

PlateConfig plate_config_from(const StructureSetup& setup) {
    const ParameterSet& s = setup.structure;
    PlateConfig c;
    c.length_x = s.real("length_x");
    c.length_y = s.real("length_y");
    c.thickness = s.real("thickness");
    c.E = s.real("E");
    c.rho = s.real("rho");
    c.nu = s.real("nu");
    if (!(c.nu < 0.5))
        throw s.error("nu", fmt::format("Poisson's ratio {} is outside (-1, 0.5)", c.nu), "use a value in (-1, 0.5)");
    c.modes = s.integer_as_int("modes");
    c.damping = s.real("damping");
    c.elements_x = s.integer_as_int("elements_x");
    c.elements_y = s.integer_as_int("elements_y");
    c.left = support_from(s.string("left"));
    c.right = support_from(s.string("right"));
    c.bottom = support_from(s.string("bottom"));
    c.top = support_from(s.string("top"));
    const std::string& solver = s.string("eigen_solver");
    c.modal.path = solver == "dense" ? EigenPath::dense : solver == "sparse" ? EigenPath::sparse : EigenPath::automatic;
    c.modal.dense_limit = s.integer_as_int("dense_limit");
    c.modal.repeated = s.string("repeated_modes") == "degenerate_pair" ? RepeatedModes::degenerate_pair : RepeatedModes::refuse;

    if (setup.pairs.empty())
        throw s.error("plugin", "plate_fe needs at least one [[actuator]] entry", "add an [[actuator]] with x and y");
    for (std::size_t i = 0; i < setup.pairs.size(); ++i) {
        const ParameterSet& p = setup.pairs[i];
        PlatePair pair;
        pair.label = fmt::format("pair{}", i + 1);
        pair.x = p.real("x");
        pair.y = p.real("y");
        pair.is_patch = p.string("type") == "patch";
        double wx = 0.0, wy = 0.0;
        if (pair.is_patch) {
            PlatePatch& q = pair.patch;
            q.length_x = p.real("patch_length_x");
            q.length_y = p.real("patch_length_y");
            q.elements_x = p.integer_as_int("patch_elements_x");
            q.elements_y = p.integer_as_int("patch_elements_y");
            q.thickness = p.real("patch_thickness");
            q.rho = p.real("patch_rho");
            q.c11 = p.real("c11");
            q.c12 = p.real("c12");
            q.c22 = p.real("c22");
            q.c66 = p.real("c66");
            q.e31 = p.real("e31");
            q.e32 = p.real("e32");
            q.eps33 = p.real("eps33");
            q.lever_arm = p.real("lever_arm");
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
    for (std::size_t d = 0; d < setup.disturbances.size(); ++d) {
        const ParameterSet& p = setup.disturbances[d];
        PlateDisturbance dist{fmt::format("d{}", d + 1), p.real("x"), p.real("y")};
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
