// hinf_common, the controller: parameters, the central controller (4.25) mapped back by (4.85)
// with its closed loop, and the objective of both plugins.
#include "hinf.hpp"

#include "flexloc/errors.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <string>
#include <utility>

namespace flexloc::hinf {

Options<Parameters> options() {
    Options<Parameters> o;
    o.real("gamma_factor", &Parameters::gamma_factor, "",
           "suboptimality: the controller is designed at gamma = gamma_factor * gamma_min")
        .above(1.0);
    o.real("gamma_tolerance", &Parameters::gamma_tolerance, "",
           "relative width of the gamma bisection bracket before the active condition is refined")
        .above(0.0)
        .at_most(0.1);
    o.real("gamma_max", &Parameters::gamma_max, "",
           "largest gamma tried; no feasible gamma below it is NumericalError(gamma_infeasible)")
        .above(0.0);
    o.integer("gamma_verdicts", &Parameters::max_verdicts,
              "most Riccati solves gamma_min may spend (bracket, bisection and root-finder together) before "
              "NumericalError(gamma_min_work_limit)")
        .in(1, 10000);
    return o;
}

namespace {

// The closed loop's blocks A_e = [A + B2~F, -B2~F; -W, A + W + Z L C2~], B_e = [B1; B1 + Z L D21~],
// C_e = [C1 + D12~F, -D12~F] from their pieces: the value (`value`) or one derivative direction.
void assemble(const Mat& BF, const Mat& W, const Mat& A, const Mat& ZLC2, const Mat& B1, const Mat& ZLD21,
              const Mat& C1, const Mat& DF, DClosedLoop& loop, bool value) {
    const Eigen::Index n = A.rows();
    Mat a(2 * n, 2 * n), b(2 * n, B1.cols()), c(C1.rows(), 2 * n);
    a << A + BF, -BF, -W, A + W + ZLC2;
    b << B1, B1 + ZLD21;
    c << C1 + DF, -DF;
    if (value) {
        loop.A.value = std::move(a);
        loop.B.value = std::move(b);
        loop.C.value = std::move(c);
    } else {
        loop.A.d.push_back(std::move(a));
        loop.B.d.push_back(std::move(b));
        loop.C.d.push_back(std::move(c));
    }
}

// D_e = D11 with zero derivatives.
void add_feedthrough(const GeneralizedPlant& plant, std::size_t design_size, DClosedLoop& loop) {
    loop.D.value = plant.D11.value;
    for (std::size_t k = 0; k < design_size; ++k)
        loop.D.d.push_back(Mat::Zero(plant.D11.value.rows(), plant.D11.value.cols()));
}

// The scaled plant's matrices both closed-loop paths use: D12~, D21~ (4.82) and B1 B1'.
struct LoopPieces {
    const Mat &A, &B1, &B2, &C1, &C2;
    const Mat D12, D21, B1B1;
    LoopPieces(const GeneralizedPlant& plant, const ScaledPlant& s)
        : A(s.A.value), B1(s.B1.value), B2(s.B2.value), C1(s.C1.value), C2(s.C2.value),
          D12(plant.D12.value * s.Su_inv), D21(s.Sy * plant.D21.value), B1B1(s.B1.value * s.B1.value.transpose()) {}
};

// Whether every off-diagonal entry of the square M is exactly zero (Eigen's test with precision 0).
bool exactly_diagonal(const Mat& M) { return M.isDiagonal(0.0); }

bool all_exactly_diagonal(const std::vector<Mat>& list) {
    return std::all_of(list.begin(), list.end(), exactly_diagonal);
}

// central_closed_loop for diagonal X, Y, dX, dY (the low-authority AREs (4.83)-(4.84) and their
// derivatives (5.30)-(5.31)): Z = (I - g^-2 Y X)^-1 and dZ are diagonal too, and every product
// with X, Y, Z or their derivatives is a row or column scaling, O(n^2) instead of a dense O(n^3)
// product. Each entry is the one nonzero term of the dense product, formed with the same
// operations in the same order (a scalar factor applied after the scaling, as Eigen's dense
// product applies it to the sum), so the loop has the dense path's bits (test_hinf.cpp checks it).
DClosedLoop diagonal_central_closed_loop(const GeneralizedPlant& plant, const ScaledPlant& s, double gamma,
                                         const Vec& x, const Vec& y, const std::vector<Mat>& dX,
                                         const std::vector<Mat>& dY, const Vec& dgamma) {
    const double g2i = 1.0 / (gamma * gamma);
    const LoopPieces pieces(plant, s);
    const auto& [A, B1, B2, C1, C2, D12, D21, B1B1] = pieces;
    const Mat F = -(B2.transpose() * x.asDiagonal());
    const Mat L = -(y.asDiagonal() * C2.transpose());
    const Vec yx = y.cwiseProduct(x);
    const Vec z = (1.0 - g2i * yx.array()).inverse().matrix();
    const Mat ZL = z.asDiagonal() * L;
    const Mat BF = B2 * F, W = g2i * (B1B1 * x.asDiagonal()), ZLC2 = ZL * C2;
    DClosedLoop loop;
    assemble(BF, W, A, ZLC2, B1, ZL * D21, C1, D12 * F, loop, true);
    for (std::size_t k = 0; k < dX.size(); ++k) {
        const double dg2i = -2.0 * g2i / gamma * dgamma[static_cast<Eigen::Index>(k)];
        const auto dx = dX[k].diagonal(), dy = dY[k].diagonal();
        const Mat dF = -(s.B2.d[k].transpose() * x.asDiagonal()) - B2.transpose() * dx.asDiagonal();
        const Mat dL = -(dy.asDiagonal() * C2.transpose()) - y.asDiagonal() * s.C2.d[k].transpose();
        const Vec m = (dg2i * yx.array() + g2i * (dy.cwiseProduct(x) + y.cwiseProduct(dx)).array()).matrix();
        const Vec dz = z.cwiseProduct(m).cwiseProduct(z);
        const Mat dB1B1 = s.B1.d[k] * B1.transpose() + B1 * s.B1.d[k].transpose();
        const Mat dZL = dz.asDiagonal() * L + z.asDiagonal() * dL;
        const Mat dW = dg2i * (B1B1 * x.asDiagonal()) + g2i * (dB1B1 * x.asDiagonal() + B1B1 * dx.asDiagonal());
        assemble(s.B2.d[k] * F + B2 * dF, dW, s.A.d[k], dZL * C2 + ZL * s.C2.d[k], s.B1.d[k], dZL * D21, s.C1.d[k],
                 D12 * dF, loop, false);
    }
    add_feedthrough(plant, dX.size(), loop);
    loop.controller = StateSpace{A + BF + W + ZLC2, -ZL * s.Sy, s.Su_inv * F, Mat::Zero(s.Su_inv.rows(), s.Sy.cols())};
    return loop;
}

}  // namespace

DClosedLoop central_closed_loop(const GeneralizedPlant& plant, const ScaledPlant& s, double gamma, const Mat& X,
                                const Mat& Y, const std::vector<Mat>& dX, const std::vector<Mat>& dY, const Vec& dgamma) {
    if (exactly_diagonal(X) && exactly_diagonal(Y) && all_exactly_diagonal(dX) && all_exactly_diagonal(dY))
        return diagonal_central_closed_loop(plant, s, gamma, X.diagonal(), Y.diagonal(), dX, dY, dgamma);
    return dense_central_closed_loop(plant, s, gamma, X, Y, dX, dY, dgamma);
}

DClosedLoop dense_central_closed_loop(const GeneralizedPlant& plant, const ScaledPlant& s, double gamma, const Mat& X,
                                      const Mat& Y, const std::vector<Mat>& dX, const std::vector<Mat>& dY,
                                      const Vec& dgamma) {
    const int n = static_cast<int>(X.rows());
    const double g2i = 1.0 / (gamma * gamma);
    const LoopPieces pieces(plant, s);
    const auto& [A, B1, B2, C1, C2, D12, D21, B1B1] = pieces;
    const Mat F = -B2.transpose() * X;  // (4.25)
    const Mat L = -Y * C2.transpose();
    const Mat Z = Eigen::PartialPivLU<Mat>(Mat::Identity(n, n) - g2i * Y * X).inverse();
    // The blocks of A_e = [A + B2~F, -B2~F; -W, A + W + Z L C2~], W = g^-2 B1 B1'X, and
    // B_e = [B1; B1 + Z L D21~], C_e = [C1 + D12~F, -D12~F].
    DClosedLoop loop;
    assemble(B2 * F, g2i * B1B1 * X, A, Z * L * C2, B1, Z * L * D21, C1, D12 * F, loop, true);
    for (size_t k = 0; k < dX.size(); ++k) {
        // (5.34)-(5.35) in these coordinates, plus the gamma terms (gamma follows gamma_min(x)).
        const double dg2i = -2.0 * g2i / gamma * dgamma[static_cast<Eigen::Index>(k)];
        const Mat dF = -s.B2.d[k].transpose() * X - B2.transpose() * dX[k];
        const Mat dL = -dY[k] * C2.transpose() - Y * s.C2.d[k].transpose();
        const Mat dZ = Z * (dg2i * Y * X + g2i * (dY[k] * X + Y * dX[k])) * Z;
        const Mat dB1B1 = s.B1.d[k] * B1.transpose() + B1 * s.B1.d[k].transpose();
        const Mat dZL = dZ * L + Z * dL;
        assemble(s.B2.d[k] * F + B2 * dF, dg2i * B1B1 * X + g2i * (dB1B1 * X + B1B1 * dX[k]), s.A.d[k],
                 dZL * C2 + Z * L * s.C2.d[k], s.B1.d[k], dZL * D21, s.C1.d[k], D12 * dF, loop, false);
    }
    add_feedthrough(plant, dX.size(), loop);
    // The central controller (4.25) in its own coordinates x_hat = x - e, mapped back by (4.85)
    // (y~ = S_y y, u = S_u^-1 u~): A_K = A + B2~F + W + Z L C2~, B_K = -Z L S_y, C_K = S_u^-1 F.
    loop.controller = StateSpace{A + B2 * F + g2i * B1B1 * X + Z * L * C2, -Z * L * s.Sy, s.Su_inv * F,
                                 Mat::Zero(s.Su_inv.rows(), s.Sy.cols())};
    return loop;
}

namespace {

void fill_tables(const GeneralizedPlant& plant, const ScaledPlant& s, const Riccati& r, Method method, Evaluation& ev) {
    // Table 6.5 style: the diagonal X, Y next to the exact ARE solutions at the same gamma.
    const std::vector<std::string> states = state_labels(plant);
    const std::string title = fmt::format("H-infinity ARE solutions at gamma = {:.8g} (diagonals, Table 6.5 style)", r.gamma);
    if (method == Method::exact) {
        ev.tables["hinf_are_solutions"] =
            column_table(title, states, {{"X_inf (4.23) exact", Vec(r.X.diagonal())}, {"Y_inf (4.24) exact", Vec(r.Y.diagonal())}});
        return;
    }
    Riccati exact;
    const Check c = solve(plant, s, Method::exact, r.gamma, exact);
    if (c.ok() || c.kind == "coupling") {
        ev.tables["hinf_are_solutions"] = column_table(title, states,
                                                       {{"X_inf (4.23) exact", Vec(exact.X.diagonal())},
                                                        {"X_inf (4.23) diagonal", Vec(r.X.diagonal())},
                                                        {"Y_inf (4.24) exact", Vec(exact.Y.diagonal())},
                                                        {"Y_inf (4.24) diagonal", Vec(r.Y.diagonal())}});
        ev.scalars["rho_xy_exact"] = exact.rho;
    } else {
        ev.tables["hinf_are_solutions"] = column_table(
            title, states, {{"X_inf (4.23) diagonal", Vec(r.X.diagonal())}, {"Y_inf (4.24) diagonal", Vec(r.Y.diagonal())}});
        ev.warnings.push_back("tables: the exact AREs have no admissible solution at the low-authority gamma: " + c.message);
    }
    // The diagonal Gramians (4.61)-(4.62) the low-authority AREs are built from, of the scaled plant (4.82).
    ev.tables["diagonal_gramians"] = column_table("Diagonal Gramians of the scaled plant (4.61)-(4.62), (4.82)", states,
                                                  {{"l_c (A, B1)", s.lc1.value},
                                                   {"l_c (A, B2~)", s.lc2.value},
                                                   {"l_o (C1, A)", s.lo1.value},
                                                   {"l_o (C2~, A)", s.lo2.value}});
}

}  // namespace

Evaluation evaluate(const GeneralizedPlant& plant, Method method, const Parameters& p, const EvaluationRequest& request) {
    if (method == Method::diagonal && !plant.block_diagonal)
        throw Error("low-authority H-infinity controller: the generalized plant must be block-diagonalized (Thm 2.6.1) first");
    const ScaledPlant s = scale(plant);
    const bool gradient = request.gradient && plant.design_size() > 0;
    const GammaMin gm = gamma_min(plant, s, method, p, gradient);
    const double gamma = p.gamma_factor * gm.value;
    Riccati r;
    const Check c = solve(plant, s, method, gamma, r);
    if (!c.ok())
        throw NumericalError("gamma_infeasible", fmt::format("gamma = {} * gamma_min = {:.8g} is not admissible: {}",
                                                             p.gamma_factor, gamma, c.message));
    std::vector<Mat> dX, dY;
    Vec dgamma;
    if (gradient) {
        differentiate(plant, s, method, r);
        dgamma = p.gamma_factor * gm.d;
        for (int k = 0; k < plant.design_size(); ++k) {
            dX.push_back(r.dX[k] + r.dX_dgamma * dgamma[k]);
            dY.push_back(r.dY[k] + r.dY_dgamma * dgamma[k]);
        }
    }
    Evaluation ev = evaluate_closed_loop(central_closed_loop(plant, s, gamma, r.X, r.Y, dX, dY, dgamma), request);
    ev.scalars["gamma_min"] = gm.value;
    ev.scalars["gamma"] = gamma;
    ev.scalars["rho_xy"] = r.rho;
    if (gm.frequency > 0.0) ev.scalars["gamma_min_frequency"] = gm.frequency;
    ev.scalars["gamma_min_verdicts"] = gm.bisection_steps;  // the work gamma_min took (issue 14 item 6), as counted against gamma_verdicts
    for (int k = 0; k < gm.d.size(); ++k) ev.scalars[fmt::format("d_gamma_min_dx{}", k + 1)] = gm.d[k];
    for (const std::string& w : gm.warnings) ev.warnings.push_back(w);
    if (ev.scalars.count("closed_loop_hinf") && !(ev.scalars.at("closed_loop_hinf") < gamma))
        ev.warnings.push_back(fmt::format("closed-loop H-infinity norm {:.8g} is not below gamma = {:.8g}{}",
                                          ev.scalars.at("closed_loop_hinf"), gamma,
                                          method == Method::diagonal ? " (the diagonal AREs are an approximation)" : ""));
    if (request.tables) fill_tables(plant, s, r, method, ev);
    return ev;
}

}  // namespace flexloc::hinf
