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
    // All steps in the reversed Schur coordinates M^ = J U' M U J = V' M V (J the reversal,
    // V = U J): there S' E~ + E~ S = -R~ is S~ E^ + E^ S~' = -R^ with the upper quasi-triangular
    // S~ = J S' J (SchurFactor::factor), the solver's form, so no reversal per step.
    const Mat V = f.vectors.rowwise().reverse();
    QuasiTriangularLyapunovSolver lyapunov;  // the ~10 chord steps' Kronecker systems eliminated once
    lyapunov.factor(f.reversed_schur, f.reversed_blocks);
    const Mat Bs = V.transpose() * B;  // G = B B' in these coordinates: Bs Bs'
    const Eigen::Index m = Bs.cols();
    // ||X|| to within the start's few per cent; from a zero (or tiny) start the first step is ~X.
    double scale = X0.norm();
    // A cap on the steps of one round: contracting steps halve at least, so 200 reach any
    // tolerance from any finite first step; without it a start X0 = 0 would step until E underflows.
    constexpr int max_steps_per_round = 200;
    // (X - X0)^ Bs of the current iterate, the sum of the steps' E^ Bs: all the steps need of X - X0.
    Mat DB = Mat::Zero(n, m);
    Mat round_steps(n, n), R, E, P, W(n, m), row;
    for (int round = 0; round < 3; ++round) {
        // The residual formed at X itself: the fixed point is that of the true residual, not of
        // the recursion below (whose rounding and the solver's accumulate).
        if (round > 0) XB.noalias() = X * B;
        R.noalias() = A.transpose() * X;
        R += R.transpose().eval();
        R.noalias() -= XB * XB.transpose();
        R += Q;
        E.noalias() = V.transpose() * R * V;
        E = -0.5 * (E + E.transpose()).eval();
        lyapunov.solve(E, row);
        double size = E.norm();
        const double first = size;
        if (round == 0) scale = std::max(scale, first);
        round_steps.setZero();
        for (int step = 0;; ++step) {
            if (step == max_steps_per_round) return false;
            // Res(X + E) = Res(X) + (A - G X)'E + E(A - G X) - E G E = -(D G E + E G D + E G E) with
            // D = X - X0: -(P W' + W P') for P = (D + E/2) Bs, W = E Bs (rank 2 m, O(n^2 m)).
            W.setZero();
            for (Eigen::Index k = 0; k < m; ++k)
                for (Eigen::Index j = 0; j < n; ++j) W.col(k) += Bs(j, k) * E.col(j);
            P = DB + 0.5 * W;
            DB += W;
            round_steps += E;
            if (size <= 1e-14 * scale) break;
            // The next right-hand side -Res = P W' + W P', each entry once (exactly symmetric).
            // Column j's upper part by columns of P and W, then mirrored.
            for (Eigen::Index j = 0; j < n; ++j) {
                double* __restrict e = E.col(j).data();
                for (Eigen::Index i = 0; i <= j; ++i) e[i] = 0.0;
                for (Eigen::Index k = 0; k < m; ++k) {
                    const double w_jk = W(j, k), p_jk = P(j, k);
                    const double* __restrict p_k = P.col(k).data();
                    const double* __restrict w_k = W.col(k).data();
                    for (Eigen::Index i = 0; i <= j; ++i) e[i] += p_k[i] * w_jk + w_k[i] * p_jk;
                }
                for (Eigen::Index i = 0; i < j; ++i) E(j, i) = e[i];
            }
            lyapunov.solve(E, row);
            const double next = E.norm();
            if (!std::isfinite(next) || !(next <= 0.5 * size)) return false;
            size = next;
        }
        X.noalias() += V * round_steps * V.transpose();
        X = (0.5 * (X + X.transpose())).eval();
        if (!X.allFinite()) return false;
        if (round > 0 && first <= 1e-13 * scale) return true;
    }
    return false;
}

}  // namespace flexloc::control
