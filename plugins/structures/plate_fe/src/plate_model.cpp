#include "plate_fe/plate_model.hpp"

#include "fe_common/mesh1d.hpp"
#include "fe_common/plant_assembly.hpp"
#include "flexloc/errors.hpp"
#include "plate_fe/acm_element.hpp"

#include <fmt/format.h>
#include <unsupported/Eigen/AutoDiff>

#include <cmath>
#include <map>
#include <tuple>

namespace flexloc::fe {

namespace {

using Dual = Eigen::AutoDiffScalar<Eigen::Vector2d>;  // derivatives with respect to (a, b)
using DualMatrix = Eigen::Matrix<Dual, 12, 12>;

double lever_arm(const PlateConfig& c, const PlatePatch& p) {
    return p.lever_arm > 0.0 ? p.lever_arm : 0.5 * (c.thickness + p.thickness);
}

struct ElementMatrices {
    Eigen::Matrix<double, 12, 12> K, M, K_a, K_b, M_a, M_b;  // values and d/da, d/db
};

ElementMatrices element_matrices(double a, double b, const Eigen::Matrix3d& D, double rho_h) {
    DualMatrix K, M;
    acm_element(Dual(a, 2, 0), Dual(b, 2, 1), D, rho_h, K, M);
    ElementMatrices e;
    for (int i = 0; i < 12; ++i)
        for (int j = 0; j < 12; ++j) {
            e.K(i, j) = K(i, j).value();
            e.M(i, j) = M(i, j).value();
            e.K_a(i, j) = K(i, j).derivatives()(0);
            e.K_b(i, j) = K(i, j).derivatives()(1);
            e.M_a(i, j) = M(i, j).derivatives()(0);
            e.M_b(i, j) = M(i, j).derivatives()(1);
        }
    return e;
}

}  // namespace

PlateModel::PlateModel(PlateConfig config) : config_(std::move(config)) {}

std::vector<std::string> PlateModel::design_variables() const {
    std::vector<std::string> names;
    for (const PlatePair& p : config_.pairs) {
        names.push_back(p.label + ".x");
        names.push_back(p.label + ".y");
    }
    return names;
}

Vec PlateModel::initial_design() const {
    Vec x(2 * config_.pairs.size());
    for (std::size_t i = 0; i < config_.pairs.size(); ++i) {
        x(static_cast<Eigen::Index>(2 * i)) = config_.pairs[i].x;
        x(static_cast<Eigen::Index>(2 * i + 1)) = config_.pairs[i].y;
    }
    return x;
}

Bounds PlateModel::design_bounds() const {
    const auto n = static_cast<Eigen::Index>(2 * config_.pairs.size());
    Bounds bounds{Vec::Zero(n), Vec(n)};
    for (std::size_t i = 0; i < config_.pairs.size(); ++i) {
        const PlatePair& p = config_.pairs[i];
        bounds.upper(static_cast<Eigen::Index>(2 * i)) = config_.length_x - (p.is_patch ? p.patch.length_x : 0.0);
        bounds.upper(static_cast<Eigen::Index>(2 * i + 1)) = config_.length_y - (p.is_patch ? p.patch.length_y : 0.0);
    }
    return bounds;
}

FeSystem PlateModel::system(const Vec& x, bool derivatives) const {
    const PlateConfig& c = config_;
    const int n_pairs = static_cast<int>(c.pairs.size()), n_design = 2 * n_pairs;
    const int n_d = static_cast<int>(c.disturbances.size());
    if (x.size() != n_design)
        throw NumericalError("design_size", fmt::format("plate_fe: design vector has {} entries, expected {}", x.size(), n_design));

    // Mesh lines through every pair / patch node / disturbance coordinate, per direction (Fig. 5.3).
    std::vector<Pin> x_pins, y_pins;
    std::vector<int> pair_x_pin(n_pairs), pair_y_pin(n_pairs), dist_x_pin(n_d), dist_y_pin(n_d);
    for (int i = 0; i < n_pairs; ++i) {
        const PlatePair& p = c.pairs[i];
        const double px = x(2 * i), py = x(2 * i + 1);
        const double wx = p.is_patch ? p.patch.length_x : 0.0, wy = p.is_patch ? p.patch.length_y : 0.0;
        if (!(px >= 0.0 && py >= 0.0 && px + wx <= c.length_x * (1 + 1e-12) && py + wy <= c.length_y * (1 + 1e-12)))
            throw NumericalError("design_outside_structure",
                                 fmt::format("plate_fe: {} at ({}, {}) {}lies outside the plate [0, {}] x [0, {}] m",
                                             p.label, px, py, p.is_patch ? "(with its patch) " : "", c.length_x, c.length_y));
        pair_x_pin[i] = static_cast<int>(x_pins.size());
        pair_y_pin[i] = static_cast<int>(y_pins.size());
        const int nx = p.is_patch ? p.patch.elements_x : 0, ny = p.is_patch ? p.patch.elements_y : 0;
        for (int j = 0; j <= nx; ++j) x_pins.push_back({px + (nx ? wx * j / nx : 0.0), 2 * i, p.label});
        for (int j = 0; j <= ny; ++j) y_pins.push_back({py + (ny ? wy * j / ny : 0.0), 2 * i + 1, p.label});
    }
    for (int d = 0; d < n_d; ++d) {
        dist_x_pin[d] = static_cast<int>(x_pins.size());
        dist_y_pin[d] = static_cast<int>(y_pins.size());
        x_pins.push_back({c.disturbances[d].x, -1, c.disturbances[d].label});
        y_pins.push_back({c.disturbances[d].y, -1, c.disturbances[d].label});
    }
    const Mesh1D mx = build_mesh_1d(c.length_x, c.length_x / c.elements_x, x_pins, n_design, 1e-9 * c.length_x);
    const Mesh1D my = build_mesh_1d(c.length_y, c.length_y / c.elements_y, y_pins, n_design, 1e-9 * c.length_y);
    if (!mx.degenerate.empty() || !my.degenerate.empty())
        throw NumericalError("degenerate_element",
                             fmt::format("plate_fe: mesh lines of {} (in {}): the element between them is degenerate "
                                         "and the model would be wrong (move one of them by at least {:.3g} m)",
                                         mx.degenerate.empty() ? my.degenerate.front() : mx.degenerate.front(),
                                         mx.degenerate.empty() ? "y" : "x",
                                         kMinElementFraction * (mx.degenerate.empty() ? c.length_y / c.elements_y
                                                                                      : c.length_x / c.elements_x)));
    if (derivatives && (!mx.conflicts.empty() || !my.conflicts.empty()))
        throw NumericalError("coinciding_nodes",
                             fmt::format("plate_fe: mesh lines of {} coincide but move differently: the mesh derivative "
                                         "is not defined there (move one of them slightly)",
                                         mx.conflicts.empty() ? my.conflicts.front() : mx.conflicts.front()));

    const int nxn = static_cast<int>(mx.nodes.size()), nyn = static_cast<int>(my.nodes.size());
    auto node = [&](int ix, int iy) { return iy * nxn + ix; };  // numbered from the lower-left, x first (2.3.6)
    // Supports: w and the tangential slope on a simply supported edge, all three DOFs on a clamped one.
    std::vector<int> dof(3 * nxn * nyn, 0);
    auto fix_edge = [&](EdgeSupport s, bool along_y, int ix_or_iy) {
        if (s == EdgeSupport::free) return;
        const int count = along_y ? nyn : nxn;
        for (int j = 0; j < count; ++j) {
            const int nd = along_y ? node(ix_or_iy, j) : node(j, ix_or_iy);
            dof[3 * nd] = -1;
            // on x = const edges the tangential slope is dw/dy = theta_x; on y = const edges -dw/dx = theta_y
            dof[3 * nd + (along_y ? 1 : 2)] = -1;
            if (s == EdgeSupport::clamped) dof[3 * nd + 1] = dof[3 * nd + 2] = -1;
        }
    };
    fix_edge(c.left, true, 0);
    fix_edge(c.right, true, nxn - 1);
    fix_edge(c.bottom, false, 0);
    fix_edge(c.top, false, nyn - 1);
    int n = 0;
    for (int& d : dof)
        if (d == 0) d = n++;

    // Materials: host plate (2.29), plus both patch layers C_p (h_p^3/12 + h_p z^2) where a patch covers.
    const double h = c.thickness;
    Eigen::Matrix3d D_plate;
    D_plate << 1.0, c.nu, 0.0, c.nu, 1.0, 0.0, 0.0, 0.0, 0.5 * (1.0 - c.nu);
    D_plate *= c.rigidity();
    auto covering_patch = [&](double cx, double cy) {
        std::vector<int> covering;
        for (int i = 0; i < n_pairs; ++i) {
            const PlatePair& p = c.pairs[i];
            if (p.is_patch && cx > x(2 * i) && cx < x(2 * i) + p.patch.length_x && cy > x(2 * i + 1) &&
                cy < x(2 * i + 1) + p.patch.length_y)
                covering.push_back(i);
        }
        return covering;
    };

    std::map<std::tuple<double, double, std::vector<int>>, ElementMatrices> cache;
    std::vector<Eigen::Triplet<double>> kt, mt;
    std::vector<std::vector<Eigen::Triplet<double>>> dkt(derivatives ? n_design : 0), dmt(derivatives ? n_design : 0);
    std::vector<Vec> coupling(n_pairs);  // K_uphi of each patch pair, free DOFs
    std::vector<std::vector<Vec>> d_coupling(n_pairs);
    for (int i = 0; i < n_pairs; ++i) {
        coupling[i] = Vec::Zero(n);
        d_coupling[i].assign(derivatives ? n_design : 0, Vec::Zero(n));
    }
    for (int ey = 0; ey + 1 < nyn; ++ey) {
        for (int ex = 0; ex + 1 < nxn; ++ex) {
            const double a = 0.5 * mx.element_length(ex), b = 0.5 * my.element_length(ey);
            const std::vector<int> patches =
                covering_patch(0.5 * (mx.nodes(ex) + mx.nodes(ex + 1)), 0.5 * (my.nodes(ey) + my.nodes(ey + 1)));
            auto key = std::make_tuple(a, b, patches);
            auto it = cache.find(key);
            if (it == cache.end()) {
                Eigen::Matrix3d D = D_plate;
                double rho_h = c.rho * h;
                for (int i : patches) {
                    const PlatePatch& p = c.pairs[i].patch;
                    // layer about the plate's mid-plane with the physical offset (h + h_p)/2;
                    // lever_arm only scales the coupling K_uphi
                    const double z = 0.5 * (c.thickness + p.thickness);
                    Eigen::Matrix3d Cp;
                    Cp << p.c11, p.c12, 0.0, p.c12, p.c22, 0.0, 0.0, 0.0, p.c66;
                    D += 2.0 * Cp * (p.thickness * p.thickness * p.thickness / 12.0 + p.thickness * z * z);
                    rho_h += 2.0 * p.rho * p.thickness;
                }
                it = cache.emplace(key, element_matrices(a, b, D, rho_h)).first;
            }
            const ElementMatrices& em = it->second;
            const int corner[4] = {node(ex, ey), node(ex + 1, ey), node(ex + 1, ey + 1), node(ex, ey + 1)};
            int g[12];
            for (int k = 0; k < 4; ++k)
                for (int j = 0; j < 3; ++j) g[3 * k + j] = dof[3 * corner[k] + j];
            // d a / d x_k and d b / d x_k: half the element-side derivatives (5.1)-(5.2)
            std::vector<std::pair<double, double>> dab(derivatives ? n_design : 0);
            for (int k = 0; k < static_cast<int>(dab.size()); ++k)
                dab[k] = {0.5 * mx.element_length_derivative(ex, k), 0.5 * my.element_length_derivative(ey, k)};
            for (int r = 0; r < 12; ++r) {
                if (g[r] < 0) continue;
                for (int s = 0; s < 12; ++s) {
                    if (g[s] < 0) continue;
                    kt.emplace_back(g[r], g[s], em.K(r, s));
                    mt.emplace_back(g[r], g[s], em.M(r, s));
                    for (int k = 0; k < static_cast<int>(dab.size()); ++k) {
                        const auto [da, db] = dab[k];
                        if (da == 0.0 && db == 0.0) continue;
                        dkt[k].emplace_back(g[r], g[s], em.K_a(r, s) * da + em.K_b(r, s) * db);
                        dmt[k].emplace_back(g[r], g[s], em.M_a(r, s) * da + em.M_b(r, s) * db);
                    }
                }
            }
            // PZT coupling (2.32) of every patch covering this element, with its size derivative
            for (int i : patches) {
                const PlatePatch& p = c.pairs[i].patch;
                const Eigen::Matrix<Dual, 12, 1> ke = acm_coupling(Dual(a, 2, 0), Dual(b, 2, 1), p.e31, p.e32, lever_arm(c, p));
                for (int r = 0; r < 12; ++r) {
                    if (g[r] < 0) continue;
                    coupling[i](g[r]) += ke(r).value();
                    for (int k = 0; k < static_cast<int>(dab.size()); ++k)
                        d_coupling[i][k](g[r]) += ke(r).derivatives()(0) * dab[k].first + ke(r).derivatives()(1) * dab[k].second;
                }
            }
        }
    }

    // Observation layout [L_u | L_w | C_zq'] (plant_assembly.hpp).
    FeSystem s;
    s.observation = Mat::Zero(n, 2 * n_pairs + 2 * n_d);
    if (derivatives) {
        bool any_patch = false;
        for (const PlatePair& p : c.pairs) any_patch = any_patch || p.is_patch;
        if (any_patch) s.d_observation.assign(n_design, Mat::Zero(n, s.observation.cols()));
    }
    for (int i = 0; i < n_pairs; ++i) {
        const PlatePair& p = c.pairs[i];
        const int corner = node(mx.pin_node[pair_x_pin[i]], my.pin_node[pair_y_pin[i]]);
        const int w = dof[3 * corner];
        if (!p.is_patch) {
            if (w >= 0) s.observation(w, i) = 1.0;
        } else {
            // Actuator input L_u = -K_uphi (2.41); the open-circuit sensor patch stiffens the plate by
            // K_uphi K_phiphi^-1 K_phiu (2.38), K_phiphi = eps33 A_p / h_p (2.34).
            const double k_phiphi = p.patch.eps33 * p.patch.length_x * p.patch.length_y / p.patch.thickness;
            s.observation.col(i) = -coupling[i];
            for (int k = 0; k < static_cast<int>(s.d_observation.size()); ++k) s.d_observation[k].col(i) = -d_coupling[i][k];
            for (Eigen::Index r = 0; r < n; ++r) {
                if (coupling[i](r) == 0.0) continue;
                for (Eigen::Index q = 0; q < n; ++q) {
                    if (coupling[i](q) == 0.0) continue;
                    kt.emplace_back(r, q, coupling[i](r) * coupling[i](q) / k_phiphi);
                    for (int k = 0; k < static_cast<int>(dkt.size()); ++k) {
                        const double d = (d_coupling[i][k](r) * coupling[i](q) + coupling[i](r) * d_coupling[i][k](q)) / k_phiphi;
                        if (d != 0.0) dkt[k].emplace_back(r, q, d);
                    }
                }
            }
        }
        if (w >= 0) s.observation(w, n_pairs + n_d + i) = 1.0;  // deflection at the pair (patch: its corner)
    }
    for (int d = 0; d < n_d; ++d) {
        const int w = dof[3 * node(mx.pin_node[dist_x_pin[d]], my.pin_node[dist_y_pin[d]])];
        if (w >= 0) {
            s.observation(w, n_pairs + d) = 1.0;
            s.observation(w, 2 * n_pairs + n_d + d) = 1.0;
        }
    }

    // Sign reference u = exp(2 x / L_x + 1.3 y / L_y): projects on every plate mode, moves smoothly.
    s.sign_reference = Vec::Zero(n);
    for (int iy = 0; iy < nyn; ++iy)
        for (int ix = 0; ix < nxn; ++ix) {
            const int nd = node(ix, iy);
            const double u = std::exp(2.0 * mx.nodes(ix) / c.length_x + 1.3 * my.nodes(iy) / c.length_y);
            const double values[3] = {u, 1.3 * u / c.length_y, -2.0 * u / c.length_x};
            for (int j = 0; j < 3; ++j)
                if (dof[3 * nd + j] >= 0) s.sign_reference(dof[3 * nd + j]) = values[j];
        }

    set_system_matrices(s, n, kt, mt, dkt, dmt);
    return s;
}

ModalPlant PlateModel::modal_plant(const Vec& x, bool derivatives) const {
    const ModalResult modal = modal_analysis(system(x, derivatives), config_.modes, derivatives, config_.modal);
    return to_modal_plant(modal, collocated_layout(config_.pairs, config_.disturbances, config_.damping,
                                                   [](const PlateDisturbance& d) { return fmt::format("({},{})", d.x, d.y); }));
}

}  // namespace flexloc::fe
