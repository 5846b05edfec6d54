// Simplified Newton-Kleinman steps for A'X + XA - X B B' X + Q = 0 (control.hpp,
// care_simplified_newton): one Schur form for all steps, the steps in its coordinates.
#include "flexloc/control.hpp"

#include "core/control_checks.hpp"
#include "core/schur_solvers.hpp"

#include <algorithm>
#include <cmath>

namespace flexloc::control {

using namespace detail;

bool care_simplified_newton(const Mat& A, const Mat& B, const Mat& Q, Mat& X) {
    const Eigen::Index n = A.rows();
    if (n == 0) return true;
    const Mat X0 = X;
    Mat XB = X0 * B;
    const Mat closed_loop = A - B * XB.transpose();
    SchurFactor f;
    f.factor(closed_loop, "care_simplified_newton");
    if (!(f.spectral_abscissa() < -stability_margin(closed_loop))) return false;
    const Mat& U = f.vectors;
    const Mat Bs = U.transpose() * B;  // G = B B' in Schur coordinates: Bs Bs'
    // ||X|| to within the start's few per cent; from a zero (or tiny) start the first step is ~X.
    double scale = X0.norm();
    // A cap on the steps of one round: contracting steps halve at least, so 200 reach any
    // tolerance from any finite first step; without it a start X0 = 0 would step until E underflows.
    constexpr int max_steps_per_round = 200;
    // In Schur coordinates (M~ = U' M U) a step solves S' E~ + E~ S = -R~ (R the residual).
    Mat total = Mat::Zero(n, n);  // (X - X0)~ of the current iterate
    Mat round_steps(n, n), R, Rs, E, P, W, row;
    auto solve_step = [&]() {  // E~ from R~ = Rs
        E = -0.5 * (Rs + Rs.transpose());
        f.solve_lyapunov(E, true, row);
        return E.norm();
    };
    for (int round = 0; round < 3; ++round) {
        // The residual formed at X itself: the fixed point is that of the true residual, not of
        // the recursion below (whose rounding and the solver's accumulate).
        if (round > 0) XB.noalias() = X * B;
        R.noalias() = A.transpose() * X;
        R += R.transpose().eval();
        R.noalias() -= XB * XB.transpose();
        R += Q;
        Rs.noalias() = U.transpose() * R * U;
        double size = solve_step();
        const double first = size;
        if (round == 0) scale = std::max(scale, first);
        round_steps.setZero();
        for (int step = 0;; ++step) {
            if (step == max_steps_per_round) return false;
            // Res(X + E) = Res(X) + (A - G X)'E + E(A - G X) - E G E = -(D G E + E G D + E G E) with
            // D = X - X0: -(P W' + W P') for P = (D + E/2) B~, W = E B~ (rank 2 m, O(n^2 m)).
            P.noalias() = total * Bs;
            P.noalias() += 0.5 * (E * Bs);
            W.noalias() = E * Bs;
            total += E;
            round_steps += E;
            if (size <= 1e-14 * scale) break;
            Rs.noalias() = -P * W.transpose();
            Rs -= W * P.transpose();
            const double next = solve_step();
            if (!std::isfinite(next) || !(next <= 0.5 * size)) return false;
            size = next;
        }
        X.noalias() += U * round_steps * U.transpose();
        X = (0.5 * (X + X.transpose())).eval();
        if (!X.allFinite()) return false;
        if (round > 0 && first <= 1e-13 * scale) return true;
    }
    return false;
}

}  // namespace flexloc::control
