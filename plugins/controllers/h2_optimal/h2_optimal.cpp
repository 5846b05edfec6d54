#include "h2_optimal.hpp"

#include "flexloc/control.hpp"
#include "flexloc/errors.hpp"

#include <Eigen/Eigenvalues>
#include <fmt/format.h>

#include <cmath>

namespace flexloc::h2_optimal {

namespace {

bool nonzero(const Mat& m) { return m.size() > 0 && m.cwiseAbs().maxCoeff() > 0.0; }

// R^(-1/2) of R = D'D (controls) or D D' (sensors); R must be positive definite: every control
// input needs a control weight, every sensor a noise weight, else the AREs' R is singular.
Mat inverse_sqrt(const Mat& R, const char* condition, const char* what, const char* fix) {
    const Eigen::SelfAdjointEigenSolver<Mat> es(R);
    const Vec ev = es.eigenvalues();
    const double largest = ev.size() ? ev.cwiseAbs().maxCoeff() : 0.0;
    // Singular values of D are sqrt(ev): the bound is 1e-12 relative on them (ev ~ 1e-10 at sensor noise 1e-5).
    if (ev.size() == 0 || !(ev[0] > 1e-24 * std::max(1.0, largest)))
        throw NumericalError(condition, fmt::format("H2-optimal design: {} has smallest eigenvalue {:.3g} (largest {:.3g}); it must be "
                                                    "positive definite: {}",
                                                    what, ev.size() ? ev[0] : 0.0, largest, fix));
    return es.operatorInverseSqrt();
}

// Stabilizing solution of A'X + XA - X P P' X + M M' = 0, P = B R^-1/2: SB02OD on (A, B, MM', R)
// (never forms R^-1, so R2 = 1e-10 costs no accuracy), then Newton steps in extended precision
// (control::refine_care): with the huge low-rank filter gains at sensor noise 1e-5, SB02OD's
// residual moves the slow closed-loop pole near the rate sensors' zero and puts noise into J.
// If SB02OD's solution is not stabilizing in extended precision, start from the long-double
// Hamiltonian instead. `margin_factor` as for control::care (1 for the filter ARE, see care).
control::CareRefinement solve_are(const char* name, const Mat& A, const Mat& B, const Mat& R, const Mat& P, const Mat& M,
                                  double margin_factor) {
    const Mat Q = M * M.transpose();
    try {
        control::CareRefinement f = control::refine_care(A, P, Mat(), M, control::care(A, B, Q, R, Mat(), margin_factor));
        if (!f.start_stabilizing) f = control::refine_care(A, P, Mat(), M, control::care_long_double(A, B, Q, R, Mat(), margin_factor));
        if (!f.start_stabilizing)
            throw NumericalError("care_no_stabilizing_solution",
                                 fmt::format("neither SB02OD's nor the long-double Hamiltonian's solution is stabilizing in extended "
                                             "precision"));
        return f;
    } catch (const NumericalError& e) {
        throw NumericalError(e.condition(), fmt::format("H2-optimal design, {}: {}", name, e.what()));
    }
}

Mat transposed_or_empty(const Mat& m) { return m.size() ? Mat(m.transpose()) : Mat(); }
Mat times_or_empty(const Mat& a, const Mat& b) { return a.size() && b.size() ? Mat(a * b) : Mat(); }
const Mat& tangent(const DMat& m, int k) {
    static const Mat none;
    return k < static_cast<int>(m.d.size()) ? m.d[k] : none;
}

}  // namespace

Options<Parameters> options() {
    Options<Parameters> o;
    o.choice("gradient", &Parameters::gradient,
             {{"envelope", GradientMethod::envelope}, {"are_sensitivities", GradientMethod::are_sensitivities}},
             "dJ/dx through the ARE sensitivities (are_sensitivities: long-double Lyapunov solves, exact to the AREs' "
             "accuracy) or with the optimal controller held fixed (envelope: no ARE derivative, less accurate at tiny "
             "sensor noise)");
    return o;
}

Design design(const GeneralizedPlant& g, GradientMethod method, bool derivatives) {
    if (nonzero(g.D11.value))
        throw NumericalError("h2_feedthrough", "H2-optimal design: D11 != 0, so every closed loop has a direct feedthrough "
                                               "w -> z and an infinite H2 norm");
    if (nonzero(g.D22.value))
        throw NumericalError("h2_d22", "H2-optimal design: the formulas assume D22 = 0 (no direct feedthrough u -> y)");
    const Mat& A = g.A.value;
    const Mat &B1 = g.B1.value, &B2 = g.B2.value, &C1 = g.C1.value, &C2 = g.C2.value;
    const Mat &D12 = g.D12.value, &D21 = g.D21.value;
    const Mat R1 = D12.transpose() * D12, R2 = D21 * D21.transpose();
    const Mat Su_inv = inverse_sqrt(R1, "D12_rank_deficient", "R1 = D12'D12",
                                    "every control input needs a nonzero control weight W_in ([weights] control)");
    const Mat Sy = inverse_sqrt(R2, "D21_rank_deficient", "R2 = D21 D21'",
                                "every sensor needs a nonzero sensor-noise weight W_sn ([weights] sensor_noise)");
    // With cross terms the AREs gain S = C1'D12 and B1 D21' terms; static control and noise
    // weights (every config of the thesis) have none.
    const double cross12 = (D12.transpose() * C1).norm(), cross21 = (B1 * D21.transpose()).norm();
    if (cross12 > 1e-12 * D12.norm() * std::max(1.0, C1.norm()) || cross21 > 1e-12 * D21.norm() * std::max(1.0, B1.norm()))
        throw NumericalError("h2_cross_terms",
                             fmt::format("H2-optimal design needs D12'C1 = 0 and B1 D21' = 0 (|D12'C1| = {:.3g}, |B1 D21'| = {:.3g}): "
                                         "use static control and sensor-noise weights",
                                         cross12, cross21));
    // Scaled factors: X-ARE with P = B2 R1^-1/2, M = C1'; Y-ARE on A' with P = C2' R2^-1/2, M = B1.
    const Mat Px = B2 * Su_inv, Mx = C1.transpose();
    const Mat Py = C2.transpose() * Sy;
    const control::CareRefinement x = solve_are("control ARE A'X + XA - X B2 R1^-1 B2'X + C1'C1 = 0", A, B2, R1, Px, Mx, 100.0);
    const control::CareRefinement y = solve_are("filter ARE AY + YA' - Y C2' R2^-1 C2 Y + B1 B1' = 0", A.transpose(),
                                                C2.transpose(), R2, Py, B1, 1.0);
    Design d;
    d.X = x.X;
    d.Y = y.X;
    d.x_residual = x.residual;
    d.y_residual = y.residual;
    const Mat PxX = Px.transpose() * d.X;  // R1^-1/2 B2'X
    const Mat YPy = d.Y * Py;              // Y C2' R2^-1/2
    d.F = -Su_inv * PxX;
    d.L = -YPy * Sy;
    // tr(R1 F Y F') = tr(R1^-1/2 B2'X Y X B2 R1^-1/2).
    d.J_riccati = (B1.transpose() * d.X * B1).trace() + (PxX * d.Y * PxX.transpose()).trace();
    ControllerMatrices& K = d.K;
    K.CK.value = -d.F;
    K.BK.value = d.L;
    // The expression evaluate_observer_closed_loop checks A_K against, in the same order.
    K.AK.value = (A - B2 * K.CK.value) + K.BK.value * C2;
    const int nd = g.design_size();
    if (!derivatives || nd == 0) return d;
    if (method == GradientMethod::envelope) {
        // The controller is held fixed (see GradientMethod): zero derivatives, one per variable.
        // Zero matrices of the values' shapes: an empty matrix never means zero (plugin.hpp, "Contract").
        K.AK.d.assign(nd, Mat::Zero(K.AK.value.rows(), K.AK.value.cols()));
        K.BK.d.assign(nd, Mat::Zero(K.BK.value.rows(), K.BK.value.cols()));
        K.CK.d.assign(nd, Mat::Zero(K.CK.value.rows(), K.CK.value.cols()));
        return d;
    }
    for (int k = 0; k < nd; ++k)
        if (nonzero(tangent(g.D12, k)) || nonzero(tangent(g.D21, k)))
            throw Error("h2_optimal: gradient = \"are_sensitivities\" assumes constant D12 and D21 (weights independent of x)");
    // (5.28)-(5.29) for these AREs: (A - P P'X)' dX + dX (A - P P'X) + dA'X + X dA - X dG X + dQ = 0.
    std::vector<control::CareDirection> x_dirs, y_dirs;
    for (int k = 0; k < nd; ++k) {
        x_dirs.push_back({tangent(g.A, k), times_or_empty(tangent(g.B2, k), Su_inv), Mat(), transposed_or_empty(tangent(g.C1, k))});
        y_dirs.push_back({transposed_or_empty(tangent(g.A, k)), times_or_empty(transposed_or_empty(tangent(g.C2, k)), Sy), Mat(),
                          tangent(g.B1, k)});
    }
    const std::vector<Mat> dX = control::care_derivatives(A, Px, Mat(), Mx, d.X, x_dirs);
    const std::vector<Mat> dY = control::care_derivatives(A.transpose(), Py, Mat(), B1, d.Y, y_dirs);
    const int n = g.states();
    for (int k = 0; k < nd; ++k) {
        const Mat dA = tangent(g.A, k).size() ? tangent(g.A, k) : Mat::Zero(n, n);
        const Mat dB2 = tangent(g.B2, k).size() ? tangent(g.B2, k) : Mat::Zero(n, B2.cols());
        const Mat dC2 = tangent(g.C2, k).size() ? tangent(g.C2, k) : Mat::Zero(C2.rows(), n);
        const Mat dF = -Su_inv * Su_inv * (dB2.transpose() * d.X + B2.transpose() * dX[k]);
        const Mat dL = -(dY[k] * C2.transpose() + d.Y * dC2.transpose()) * Sy * Sy;
        K.CK.d.push_back(-dF);
        K.BK.d.push_back(dL);
        K.AK.d.push_back(dA - dB2 * K.CK.value + B2 * dF + dL * C2 + d.L * dC2);
    }
    return d;
}

Evaluation evaluate(const GeneralizedPlant& plant, GradientMethod method, const EvaluationRequest& request) {
    const Design d = design(plant, method, request.gradient);
    // The closed loop in (x, e = x - x^) is [A + B2 F, -B2 F; 0, A + L C2]: its Gramians come from
    // the two half-size Schur forms, and the observer's huge gains (|L| ~ 1e5 at sensor noise
    // 1e-5) never meet A_K's cancellation A_K - B_K C2. They give the gradient (and stability).
    Evaluation ev = evaluate_observer_closed_loop(plant, d.K, request);
    // J itself is the Riccati formula: the same number, but from the ARE solutions refined in
    // extended precision instead of double-precision Gramians of a loop with gains ~1e5 and a pole
    // near s = 0, so it is smooth in x to far below the Gramian route's rounding (README.md).
    const double J_gramian = ev.J;
    ev.J = d.J_riccati;
    ev.scalars["J_gramian"] = J_gramian;
    ev.scalars["x_are_residual"] = d.x_residual;
    ev.scalars["y_are_residual"] = d.y_residual;
    if (!(std::abs(J_gramian - d.J_riccati) <= 1e-6 * std::abs(d.J_riccati)))
        ev.warnings.push_back(fmt::format("tr(B1'XB1) + tr(R1 F Y F') = {:.12g} and the closed-loop Gramians' H2^2 {:.12g} differ by "
                                          "{:.3g} relative: the ARE solutions or the Gramians are inaccurate",
                                          d.J_riccati, J_gramian, std::abs(J_gramian - d.J_riccati) / std::abs(d.J_riccati)));
    if (request.tables)
        ev.tables["h2_are_solutions"] = column_table("H2 ARE solutions (diagonals)", state_labels(plant),
                                                     {{"X (control ARE)", Vec(d.X.diagonal())},
                                                      {"Y (filter ARE)", Vec(d.Y.diagonal())}});
    return ev;
}

}  // namespace flexloc::h2_optimal
