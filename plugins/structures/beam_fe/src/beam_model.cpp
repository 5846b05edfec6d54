#include "beam_fe/beam_model.hpp"

#include "beam_fe/beam_element.hpp"
#include "fe_common/mesh1d.hpp"
#include "fe_common/plant_assembly.hpp"
#include "flexloc/errors.hpp"

#include <fmt/format.h>
#include <unsupported/Eigen/AutoDiff>

#include <cmath>

namespace flexloc::fe {

namespace {

using Dual = Eigen::AutoDiffScalar<Eigen::Matrix<double, 1, 1>>;

double lever_arm(const BeamConfig& c, const BeamPatch& p) {
    return p.lever_arm > 0.0 ? p.lever_arm : 0.5 * (c.thickness + p.thickness);
}
double patch_width(const BeamConfig& c, const BeamPatch& p) { return p.width > 0.0 ? p.width : c.width; }

// Free-DOF numbering: node i has v = 2i, theta = 2i + 1; supported DOFs are removed (Sec. 2.3.6).
std::vector<int> free_dof_map(int nodes, EndSupport left, EndSupport right, int& free_count) {
    std::vector<int> map(2 * nodes, 0);
    auto fix = [&](int node, EndSupport s) {
        if (s == EndSupport::simply_supported || s == EndSupport::clamped) map[2 * node] = -1;
        if (s == EndSupport::clamped) map[2 * node + 1] = -1;
    };
    fix(0, left);
    fix(nodes - 1, right);
    free_count = 0;
    for (int& m : map)
        if (m == 0) m = free_count++;
    return map;
}

}  // namespace

BeamModel::BeamModel(BeamConfig config) : config_(std::move(config)) {}

std::vector<std::string> BeamModel::design_variables() const {
    std::vector<std::string> names;
    for (const BeamPair& p : config_.pairs) names.push_back(p.label + ".x");
    return names;
}

Vec BeamModel::initial_design() const {
    Vec x(config_.pairs.size());
    for (std::size_t i = 0; i < config_.pairs.size(); ++i) x(static_cast<Eigen::Index>(i)) = config_.pairs[i].position;
    return x;
}

Bounds BeamModel::design_bounds() const {
    const auto n = static_cast<Eigen::Index>(config_.pairs.size());
    Bounds b{Vec::Zero(n), Vec::Constant(n, config_.length)};
    for (Eigen::Index i = 0; i < n; ++i)
        if (config_.pairs[i].is_patch) b.upper(i) = config_.length - config_.pairs[i].patch.length;
    return b;
}

FeSystem BeamModel::system(const Vec& x, bool derivatives) const {
    const BeamConfig& c = config_;
    const int n_pairs = static_cast<int>(c.pairs.size());
    if (x.size() != n_pairs)
        throw NumericalError("design_size", fmt::format("beam_fe: design vector has {} entries, expected {}", x.size(), n_pairs));
    // Pins: every pair (a patch: each of its nodes, all moving with its left end) and disturbance.
    std::vector<Pin> pins;
    std::vector<int> pair_pin(n_pairs), disturbance_pin(c.disturbances.size());
    for (int i = 0; i < n_pairs; ++i) {
        const BeamPair& p = c.pairs[i];
        const double end = x(i) + (p.is_patch ? p.patch.length : 0.0);
        if (!(x(i) >= 0.0 && end <= c.length * (1 + 1e-12)))
            throw NumericalError("design_outside_structure",
                                 fmt::format("beam_fe: {} at x = {} {}lies outside the beam [0, {}] m", p.label, x(i),
                                             p.is_patch ? fmt::format("(patch to {}) ", end) : "", c.length));
        pair_pin[i] = static_cast<int>(pins.size());
        if (!p.is_patch) {
            pins.push_back({x(i), i, p.label, true});
        } else {
            for (int j = 0; j <= p.patch.elements; ++j)
                pins.push_back({x(i) + p.patch.length * j / p.patch.elements, i, p.label});
        }
    }
    for (std::size_t d = 0; d < c.disturbances.size(); ++d) {
        disturbance_pin[d] = static_cast<int>(pins.size());
        pins.push_back({c.disturbances[d].position, -1, c.disturbances[d].label});
    }
    // A point pair closer than a tenth of the base element length to another node rides inside an
    // element instead (consistent load vector), see mesh1d.hpp.
    const double h_max = c.length / c.elements;
    const Mesh1D mesh = build_mesh_1d(c.length, h_max, pins, n_pairs, 1e-9 * c.length, 0.1 * h_max);
    if (!mesh.degenerate.empty())
        throw NumericalError("degenerate_element",
                             fmt::format("beam_fe: nodes of {}: the element between them is degenerate and the model "
                                         "would be wrong (move one of them by at least {:.3g} m)",
                                         mesh.degenerate.front(), kMinElementFraction * h_max));
    if (derivatives && !mesh.conflicts.empty())
        throw NumericalError("coinciding_nodes",
                             fmt::format("beam_fe: {} share one node but move differently: the mesh derivative is not "
                                         "defined there (move one of them slightly)", mesh.conflicts.front()));

    const int nodes = static_cast<int>(mesh.nodes.size());
    int n = 0;
    const std::vector<int> dof = free_dof_map(nodes, c.left, c.right, n);

    // Section properties per element: host beam plus both patch layers where a patch covers it.
    const int n_elements = mesh.elements();
    std::vector<double> EI(n_elements, c.EI), rhoA(n_elements, c.rhoA);
    for (int e = 0; e < n_elements; ++e) {
        const double mid = 0.5 * (mesh.nodes(e) + mesh.nodes(e + 1));
        for (int i = 0; i < n_pairs; ++i) {
            const BeamPair& p = c.pairs[i];
            if (!p.is_patch || mid <= x(i) || mid >= x(i) + p.patch.length) continue;
            // bending stiffness of a layer about the beam's mid-plane: its own plus the parallel-axis
            // term with the physical offset (h + h_p)/2 (lever_arm only scales the coupling K_uphi)
            const double b = patch_width(c, p.patch), h = p.patch.thickness, d = 0.5 * (c.thickness + h);
            EI[e] += 2.0 * p.patch.E * (b * h * h * h / 12.0 + b * h * d * d);
            rhoA[e] += 2.0 * p.patch.rho * b * h;
        }
    }

    std::vector<Eigen::Triplet<double>> k_triplets, m_triplets;
    std::vector<std::vector<Eigen::Triplet<double>>> dk_triplets(derivatives ? n_pairs : 0),
        dm_triplets(derivatives ? n_pairs : 0);
    for (int e = 0; e < n_elements; ++e) {
        Dual l(mesh.element_length(e), Eigen::Matrix<double, 1, 1>::Ones());
        const Eigen::Matrix<Dual, 4, 4> ke = beam_element_stiffness(l, EI[e]);
        const Eigen::Matrix<Dual, 4, 4> me = beam_element_mass(l, rhoA[e]);
        const int g[4] = {dof[2 * e], dof[2 * e + 1], dof[2 * e + 2], dof[2 * e + 3]};
        for (int a = 0; a < 4; ++a) {
            if (g[a] < 0) continue;
            for (int b = 0; b < 4; ++b) {
                if (g[b] < 0) continue;
                k_triplets.emplace_back(g[a], g[b], ke(a, b).value());
                m_triplets.emplace_back(g[a], g[b], me(a, b).value());
                for (int k = 0; k < static_cast<int>(dk_triplets.size()); ++k) {
                    const double dl = mesh.element_length_derivative(e, k);  // (5.1)-(5.2)
                    if (dl == 0.0) continue;
                    dk_triplets[k].emplace_back(g[a], g[b], ke(a, b).derivatives()(0) * dl);
                    dm_triplets[k].emplace_back(g[a], g[b], me(a, b).derivatives()(0) * dl);
                }
            }
        }
    }

    // Observation layout [L_u | L_w | C_zq'] (plant_assembly.hpp).
    const int n_d = static_cast<int>(c.disturbances.size());
    FeSystem s;
    s.observation = Mat::Zero(n, 2 * n_pairs + 2 * n_d);
    auto v_dof = [&](int node) { return dof[2 * node]; };
    bool any_embedded = false;
    for (int i = 0; i < n_pairs; ++i) any_embedded = any_embedded || mesh.pin_node[pair_pin[i]] < 0;
    if (derivatives && any_embedded) s.d_observation.assign(n_pairs, Mat::Zero(n, 2 * n_pairs + 2 * n_d));
    for (int i = 0; i < n_pairs; ++i) {
        const BeamPair& p = c.pairs[i];
        const int first = mesh.pin_node[pair_pin[i]];
        if (!p.is_patch && first < 0) {
            // Point load inside element e at xi: consistent load vector N(xi) (Hermite, 2.18 on
            // [0, 1]); the deflection output there is N(xi)' q as well.
            const int e = mesh.pin_element[pair_pin[i]];
            const double t = mesh.pin_xi[pair_pin[i]], l = mesh.element_length(e);
            const double N[4] = {1 - 3 * t * t + 2 * t * t * t, l * (t - 2 * t * t + t * t * t), 3 * t * t - 2 * t * t * t,
                                 l * (t * t * t - t * t)};
            const double N_t[4] = {-6 * t + 6 * t * t, l * (1 - 4 * t + 3 * t * t), 6 * t - 6 * t * t, l * (3 * t * t - 2 * t)};
            const double N_l[4] = {0.0, t - 2 * t * t + t * t * t, 0.0, t * t * t - t * t};
            for (int a = 0; a < 4; ++a) {
                const int g = dof[2 * e + a];
                if (g < 0) continue;
                s.observation(g, i) = N[a];
                s.observation(g, n_pairs + n_d + i) = N[a];
                for (int k = 0; k < static_cast<int>(s.d_observation.size()); ++k) {
                    const double d = N_t[a] * mesh.pin_xi_derivative(pair_pin[i], k) +
                                     N_l[a] * mesh.element_length_derivative(e, k);
                    s.d_observation[k](g, i) = d;
                    s.d_observation[k](g, n_pairs + n_d + i) = d;
                }
            }
            continue;
        }
        if (!p.is_patch) {
            if (v_dof(first) >= 0) s.observation(v_dof(first), i) = 1.0;
        } else {
            // (2.3.4) with the lever arm: a voltage on the patch gives end moments +-e31 b z;
            // K_phiphi = eps33 b l_p / h_p (2.34). Actuator input L_u = -K_uphi (2.41).
            const int last = mesh.pin_node[pair_pin[i] + p.patch.elements];
            const double b = patch_width(c, p.patch), z = lever_arm(c, p.patch);
            Vec coupling = Vec::Zero(n);
            if (dof[2 * first + 1] >= 0) coupling(dof[2 * first + 1]) = p.patch.e31 * b * z;
            if (dof[2 * last + 1] >= 0) coupling(dof[2 * last + 1]) = -p.patch.e31 * b * z;
            const double k_phiphi = p.patch.eps33 * b * p.patch.length / p.patch.thickness;
            s.observation.col(i) = -coupling;
            // Open-circuit sensor patch: static condensation (2.38) adds K_uphi K_phiphi^-1 K_phiu.
            // Its entries do not depend on x (fixed patch size and element count), so no derivative.
            for (Eigen::Index a = 0; a < n; ++a)
                for (Eigen::Index b2 = 0; b2 < n; ++b2)
                    if (coupling(a) != 0.0 && coupling(b2) != 0.0)
                        k_triplets.emplace_back(a, b2, coupling(a) * coupling(b2) / k_phiphi);
        }
        // performance output: deflection at the pair (a patch: at its left end, as Sec. 6.3-6.4)
        if (v_dof(first) >= 0) s.observation(v_dof(first), n_pairs + n_d + i) = 1.0;
    }
    for (int d = 0; d < n_d; ++d) {
        const int node = mesh.pin_node[disturbance_pin[d]];
        if (v_dof(node) >= 0) {
            s.observation(v_dof(node), n_pairs + d) = 1.0;
            s.observation(v_dof(node), 2 * n_pairs + n_d + d) = 1.0;
        }
    }

    // Sign reference u(x) = exp(2 x / L) (and its slope at the rotations): its projection on every
    // beam mode is far from zero and moves smoothly with the mesh.
    s.sign_reference = Vec::Zero(n);
    for (int node = 0; node < nodes; ++node) {
        const double u = std::exp(2.0 * mesh.nodes(node) / c.length);
        if (dof[2 * node] >= 0) s.sign_reference(dof[2 * node]) = u;
        if (dof[2 * node + 1] >= 0) s.sign_reference(dof[2 * node + 1]) = 2.0 * u / c.length;
    }

    set_system_matrices(s, n, k_triplets, m_triplets, dk_triplets, dm_triplets);
    return s;
}

ModalPlant BeamModel::modal_plant(const Vec& x, bool derivatives) const {
    const ModalResult modal = modal_analysis(system(x, derivatives), config_.modes, derivatives, config_.modal);
    return to_modal_plant(modal, collocated_layout(config_.pairs, config_.disturbances, config_.damping,
                                                   [](const BeamDisturbance& d) { return fmt::format("{}", d.position); }));
}

}  // namespace flexloc::fe
