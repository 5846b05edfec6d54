// control::refine_care and control::care_derivatives: a Riccati solution and its derivatives in
// extended precision (long double), for AREs with huge low-rank gains (H-infinity filter ARE at
// sensor noise 1e-5, Table 6.2).
#include "core/schur_solvers.hpp"
#include "flexloc/control.hpp"
#include "flexloc/errors.hpp"

#include <Eigen/Eigenvalues>
#include <fmt/format.h>

#include <cmath>
#include <limits>

namespace flexloc::control {

namespace {

using detail::LongMat;
using LongVec = Eigen::Matrix<long double, Eigen::Dynamic, 1>;

LongMat symmetric_part(const LongMat& M) { return 0.5L * (M + M.transpose()); }

// A E + E A' = C (C symmetric) for one long-double A, factored once: A = D Ab D^-1 with an exact
// power-of-two D (DGEBAL on the rounded A), Ab = U S U' (Eigen RealSchur), then the
// Bartels-Stewart sweep shared with the double-precision Gramians on S.
class LongLyapunov {
public:
    explicit LongLyapunov(const LongMat& A) {
        Mat rounded = A.cast<double>();
        d_ = detail::balance_diagonally(rounded).cast<long double>();
        const Eigen::RealSchur<LongMat> schur(d_.cwiseInverse().asDiagonal() * A * d_.asDiagonal(), /*computeU=*/true);
        ok_ = schur.info() == Eigen::Success;
        if (!ok_) return;
        S_ = schur.matrixT();
        U_ = schur.matrixU();
        const Eigen::Index n = S_.rows();
        for (Eigen::Index j = 0; j < n; ++j)
            for (Eigen::Index i = j + 2; i < n; ++i) S_(i, j) = 0.0L;
        detail::quasi_triangular_blocks(S_, blocks_);
    }
    bool ok() const { return ok_; }
    // max Re(lambda(A)) from the diagonal blocks of S.
    long double spectral_abscissa() const {
        LongVec wr, wi;
        detail::quasi_triangular_eigenvalues(S_, blocks_, wr, wi);
        return wr.size() ? wr.maxCoeff() : -std::numeric_limits<long double>::infinity();
    }
    // False when the solution is not finite (A and -A' with common eigenvalues).
    bool solve(const LongMat& C, LongMat& E) const {
        LongMat Y = symmetric_part(U_.transpose() * (d_.cwiseInverse().asDiagonal() * C * d_.cwiseInverse().asDiagonal()) * U_);
        LongMat row;
        detail::solve_quasi_triangular_lyapunov(S_, blocks_, Y, row);
        E = d_.asDiagonal() * symmetric_part(U_ * Y * U_.transpose()) * d_.asDiagonal();
        return E.allFinite();
    }

private:
    LongVec d_;
    LongMat S_, U_;
    std::vector<Eigen::Index> blocks_;
    bool ok_ = false;
};

LongMat lift(const Mat& M) { return M.cast<long double>(); }

// G = P P' - N N' and Q = M M' in long double (products of the factors, not of rounded products).
LongMat quadratic_term(const LongMat& p, const Mat& N) {
    LongMat G = p * p.transpose();
    if (N.size() > 0) {
        const LongMat n = lift(N);
        G -= n * n.transpose();
    }
    return G;
}

}  // namespace

CareRefinement refine_care(const Mat& A, const Mat& P, const Mat& N, const Mat& M, const Mat& X0, int max_steps) {
    const LongMat a = lift(A), G = quadratic_term(lift(P), N), m = lift(M), Q = m * m.transpose();
    const long double q_norm = Q.norm();
    // Relative residual of X, and the residual itself.
    auto residual = [&](const LongMat& X, LongMat& R) {
        const LongMat AX = a.transpose() * X, XGX = X * G * X;
        R = symmetric_part(AX + AX.transpose() - XGX + Q);
        const long double scale = AX.norm() + XGX.norm() + q_norm;
        return scale > 0.0L ? R.norm() / scale : R.norm();
    };
    CareRefinement out;
    LongMat X = symmetric_part(lift(X0)), R;
    long double relative = residual(X, R);
    out.initial_residual = static_cast<double>(relative);
    // Full Newton (Kleinman) steps from a stabilizing start. The residual need not fall
    // monotonically (the dropped E G E term), so every step is taken and the best iterate kept,
    // stopping two steps after the best residual is below 1e-12 without improving, or after
    // `max_steps`. Only iterates with A - G X stable count (an overshoot can land on the solution
    // with a slow pole mirrored). Measured behaviour: docs/numerics.md.
    LongMat best = X;
    long double best_relative = relative;
    int since_best = 0;
    for (int step = 0; step < max_steps; ++step) {
        // (A - G X)'E + E (A - G X) + R = 0, i.e. S E + E S' = -R with S = (A - G X)'.
        const LongLyapunov lyapunov((a - G * X).transpose());
        if (!lyapunov.ok() || !(lyapunov.spectral_abscissa() < 0.0L)) {
            if (step == 0) out.start_stabilizing = false;
            break;
        }
        if (step > 0) {
            if (relative < best_relative) {
                best = X;
                best_relative = relative;
                since_best = 0;
            } else {
                ++since_best;
            }
        }
        if (!(best_relative > 1e-18L) || (best_relative < 1e-12L && since_best >= 2)) break;
        LongMat E;
        if (!lyapunov.solve(-R, E)) break;
        X = symmetric_part(X + E);
        relative = residual(X, R);
        if (!std::isfinite(static_cast<double>(relative))) break;
        ++out.steps;
    }
    out.X = best.cast<double>();
    out.residual = static_cast<double>(best_relative);
    return out;
}

std::vector<Mat> care_derivatives(const Mat& A, const Mat& P, const Mat& N, const Mat& M, const Mat& X,
                                  const std::vector<CareDirection>& directions) {
    const LongMat a = lift(A), p = lift(P), m = lift(M), x = lift(X);
    const LongMat G = quadratic_term(p, N);
    const LongLyapunov lyapunov((a - G * x).transpose());
    if (!lyapunov.ok())
        throw NumericalError("lyapunov_schur_failed", "flexloc::control::care_derivatives: no real Schur form of A - G X");
    std::vector<Mat> out;
    out.reserve(directions.size());
    for (const CareDirection& dir : directions) {
        LongMat rhs = LongMat::Zero(a.rows(), a.cols());
        if (dir.dA.size() > 0) {
            const LongMat t = lift(dir.dA).transpose() * x;
            rhs += t + t.transpose();
        }
        LongMat dG = LongMat::Zero(a.rows(), a.cols());
        if (dir.dP.size() > 0) {
            const LongMat t = lift(dir.dP) * p.transpose();
            dG += t + t.transpose();
        }
        if (dir.dN.size() > 0) {
            const LongMat t = lift(dir.dN) * lift(N).transpose();
            dG -= t + t.transpose();
        }
        rhs -= x * dG * x;
        if (dir.dM.size() > 0) {
            const LongMat t = lift(dir.dM) * m.transpose();
            rhs += t + t.transpose();
        }
        LongMat dX;
        if (!lyapunov.solve(-symmetric_part(rhs), dX))
            throw NumericalError("lyapunov_singular",
                                 "flexloc::control::care_derivatives: A - G X has eigenvalues with lambda_i + lambda_j ~ 0");
        out.push_back(dX.cast<double>());
    }
    return out;
}

}  // namespace flexloc::control
