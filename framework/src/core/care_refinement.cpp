// control::refine_care and control::care_derivatives: a Riccati solution and its derivatives in
// extended precision (long double), for AREs with huge low-rank gains (H-infinity filter ARE at
// sensor noise 1e-5, Table 6.2).
#include "core/care_refinement.hpp"
#include "core/control_checks.hpp"
#include "core/schur_solvers.hpp"
#include "flexloc/control.hpp"
#include "flexloc/errors.hpp"

#include <Eigen/Eigenvalues>
#include <fmt/format.h>

#include <array>
#include <cmath>
#include <limits>
#include <memory>
#include <utility>

namespace flexloc::control {

namespace {

using detail::LongMat;
using LongVec = Eigen::Matrix<long double, Eigen::Dynamic, 1>;

LongMat symmetric_part(const LongMat& M) { return 0.5L * (M + M.transpose()); }

// The strictly lower triangle from the upper one (after a product formed into the upper only).
void mirror_upper(LongMat& M) {
    for (Eigen::Index j = 0; j < M.cols(); ++j)
        for (Eigen::Index i = j + 1; i < M.rows(); ++i) M(i, j) = M(j, i);
}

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
    // False when the solution is not finite (A and -A' with common eigenvalues). C and E are
    // symmetric, so each two-sided product forms one triangle (3 n^3 multiplications, not 4).
    bool solve(const LongMat& C, LongMat& E) const {
        const LongVec d_inverse = d_.cwiseInverse();
        LongMat T = d_inverse.asDiagonal() * C * d_inverse.asDiagonal() * U_;
        LongMat Y(S_.rows(), S_.cols());
        Y.triangularView<Eigen::Upper>() = U_.transpose() * T;
        mirror_upper(Y);
        LongMat row;
        detail::solve_quasi_triangular_lyapunov(S_, blocks_, Y, row);
        T.noalias() = U_ * Y;
        E.resize(S_.rows(), S_.cols());
        E.triangularView<Eigen::Upper>() = T * U_.transpose();
        mirror_upper(E);
        E = d_.asDiagonal() * E * d_.asDiagonal();
        return E.allFinite();
    }

private:
    LongVec d_;
    LongMat S_, U_;
    std::vector<Eigen::Index> blocks_;
    bool ok_ = false;
};

LongMat lift(const Mat& M) { return M.cast<long double>(); }

// The same equation on a double-precision real Schur form (balanced like LongLyapunov, then
// DGEES or Eigen through detail::SchurFactor): C rounded to double, E lifted back. For Newton
// steps whose residual is formed in long double: the fixed point is the long-double one, and a
// correction only needs to be accurate enough to contract (measured 1e-12 .. 8e-3 relative on
// the thesis' filter AREs at sensor noise 1e-5, docs/numerics.md).
class DoubleLyapunov {
public:
    explicit DoubleLyapunov(const LongMat& A) {
        Mat balanced = A.cast<double>();
        d_ = detail::balance_diagonally(balanced);
        try {
            factor_.factor(balanced, "flexloc::control::refine_care");
            ok_ = factor_.wr.allFinite();
        } catch (const NumericalError&) {
            ok_ = false;
        }
    }
    bool ok() const { return ok_; }
    long double spectral_abscissa() const { return factor_.spectral_abscissa(); }
    bool solve(const LongMat& C, LongMat& E) const {
        const Vec d_inverse = d_.cwiseInverse();
        const Mat T = d_inverse.asDiagonal() * C.cast<double>() * d_inverse.asDiagonal() * factor_.vectors;
        Mat Y = factor_.vectors.transpose() * T, row;
        factor_.solve_lyapunov(Y, false, row);
        const Mat Eb = factor_.vectors * Y * factor_.vectors.transpose();
        E = (d_.asDiagonal() * (0.5 * (Eb + Eb.transpose())) * d_.asDiagonal()).cast<long double>();
        return E.allFinite();
    }

private:
    Vec d_;
    detail::SchurFactor factor_;
    bool ok_ = false;
};


// The factored ARE A'X + XA - X G X + Q = 0, G = P P' - N N', Q = M M', of refine_care and
// care_derivatives in long double. G X and X G X are formed from the factors (X P, X N: n x m
// products), never G itself: products of the factors, not of rounded products, and n^2 m work
// instead of n^3.
struct FactoredAre {
    LongMat a, p, n, Q;
    long double q_norm;
    FactoredAre(const Mat& A, const Mat& P, const Mat& N, const Mat& M)
        : a(lift(A)), p(lift(P)), n(lift(N)), Q(lift(M) * lift(M).transpose()), q_norm(Q.norm()) {}
    // X G X for a symmetric X.
    LongMat quadratic(const LongMat& X) const {
        const LongMat Xp = X * p;
        LongMat XGX = Xp * Xp.transpose();
        if (n.size() > 0) {
            const LongMat Xn = X * n;
            XGX -= Xn * Xn.transpose();
        }
        return XGX;
    }
    // Relative residual of X, and the residual itself.
    long double residual(const LongMat& X, LongMat& R) const {
        const LongMat AX = a.transpose() * X, XGX = quadratic(X);
        R = symmetric_part(AX + AX.transpose() - XGX + Q);
        const long double scale = AX.norm() + XGX.norm() + q_norm;
        return scale > 0.0L ? R.norm() / scale : R.norm();
    }
    // The Newton operator at X: (A - G X)'E + E (A - G X) = C, i.e. S E + E S' = C with S = (A - G X)',
    // factored as `Factor` (LongLyapunov or DoubleLyapunov).
    template <class Factor>
    std::shared_ptr<const Factor> newton_operator(const LongMat& X) const {
        return std::make_shared<const Factor>(operator_matrix(X));
    }
    // S = (A - G X)' in long double.
    LongMat operator_matrix(const LongMat& X) const {
        LongMat closed_loop = a - p * (p.transpose() * X);
        if (n.size() > 0) closed_loop += n * (n.transpose() * X);
        return closed_loop.transpose();
    }
};

template <class Factor>
bool stable(const Factor& f) {
    return f.ok() && f.spectral_abscissa() < 0.0L;
}

bool same(const Mat& a, const Mat& b) { return a.rows() == b.rows() && a.cols() == b.cols() && (a.array() == b.array()).all(); }

// The Newton operator S E + E S' at the X refine_care returns, S = (A - G X)' in long double,
// factored once for the final judgment and for care_derivatives' solves: on a double Schur form
// (`fast`), each solve then refined against S's long-double residual (solve below), or on a
// long-double Schur form (`reference`, refine_care's long-double path and the fallback of a
// refined solve that does not converge, made when first needed).
class FinalOperator {
public:
    FinalOperator(LongMat S, bool long_double) : S_(std::move(S)) {
        if (long_double) reference_ = std::make_shared<const LongLyapunov>(S_);
        else fast_ = std::make_shared<const DoubleLyapunov>(S_);
    }
    bool ok() const { return fast_ ? fast_->ok() : reference_->ok(); }
    bool stable() const { return fast_ ? control::stable(*fast_) : control::stable(*reference_); }
    // S E + E S' = C. On the double form: E from the double solve, then corrections solved on
    // the same form for the residual C - (S E + E S') formed in long double, while they contract
    // (the double solve's relative error, measured 1.6e-6 on the Sec. 6.1 beam's filter ARE, is
    // the contraction factor). The corrections end at cond * eps_ld ||E||, the long-double solve's
    // own accuracy (numerics.md "Riccati refinement in long double"): a correction that cuts the
    // previous one by less than 10x is that floor, accepted below 1e-8 ||E||; otherwise (or when
    // the double form has none, e.g. eigenvalues with lambda_i + lambda_j rounding to 0 in double)
    // the long-double Schur form of S solves it. False when the solution is not finite.
    bool solve(const LongMat& C, LongMat& E) const {
        if (fast_ && fast_->ok() && refined_solve(C, E)) return true;
        if (!reference_) reference_ = std::make_shared<const LongLyapunov>(S_);
        return reference_->ok() && reference_->solve(C, E);
    }
    // Whether a Schur form of S exists (after a failed solve: the long-double one too).
    bool factored() const { return (fast_ && fast_->ok()) || (reference_ && reference_->ok()); }
    bool used_long_double() const { return reference_ != nullptr; }
    bool refined_solve(const LongMat& C, LongMat& E) const {
        constexpr int max_corrections = 4;
        constexpr long double converged = 1e-17L, floor_accepted = 1e-8L, contraction = 0.1L;
        if (!fast_->solve(C, E)) return false;
        LongMat SE, R, dE;
        long double previous = std::numeric_limits<long double>::infinity();
        for (int k = 0; k < max_corrections; ++k) {
            SE.noalias() = S_ * E;
            R = C - SE - SE.transpose();
            if (!fast_->solve(R, dE)) return false;
            E += dE;
            const long double relative = dE.norm() / std::max(E.norm(), std::numeric_limits<long double>::min());
            if (!std::isfinite(static_cast<double>(relative))) return false;
            if (relative <= converged) return true;
            if (relative > contraction * previous) return relative < floor_accepted;
            previous = relative;
        }
        return previous < floor_accepted;
    }

private:
    LongMat S_;
    std::shared_ptr<const DoubleLyapunov> fast_;
    mutable std::shared_ptr<const LongLyapunov> reference_;
};

// refine_care's final operator at the X it returns, for care_derivatives of the same equation at
// that X (hinf_common and h2_optimal differentiate right after refining): the same matrix
// factored by the same code, so a hit changes no bit of the derivatives and saves one Schur form.
// Per thread (sweeps evaluate on several); the last two, for an X- and a Y-ARE refined in turn.
struct CachedNewtonOperator {
    Mat A, P, N, M, X;
    std::shared_ptr<const FinalOperator> factor;
    bool matches(const Mat& a, const Mat& p, const Mat& n, const Mat& m, const Mat& x) const {
        return factor && same(A, a) && same(P, p) && same(N, n) && same(M, m) && same(X, x);
    }
};
struct NewtonOperatorCache {
    std::array<CachedNewtonOperator, 2> entries;
    std::size_t next = 0;
    void store(CachedNewtonOperator entry) {
        entries[next] = std::move(entry);
        next = (next + 1) % entries.size();
    }
    // The most recent match first (the same X refined twice: the later refinement's form).
    std::shared_ptr<const FinalOperator> find(const Mat& A, const Mat& P, const Mat& N, const Mat& M, const Mat& X) const {
        for (std::size_t i = 1; i <= entries.size(); ++i) {
            const CachedNewtonOperator& e = entries[(next + entries.size() - i) % entries.size()];
            if (e.matches(A, P, N, M, X)) return e.factor;
        }
        return nullptr;
    }
};
NewtonOperatorCache& newton_operator_cache() {
    thread_local NewtonOperatorCache cache;
    return cache;
}

struct NewtonPass {
    LongMat best;
    long double initial_relative = 0.0L, best_relative = 0.0L;
    int steps = 0, factorizations = 0;
    bool start_stabilizing = true;
    bool unstable_iterate = false;  // A - G X unstable at an iterate after the start
};

// Newton (Kleinman) steps from a stabilizing start X0 on `Factor` Schur forms, full or simplified
// (detail::CareNewtonOptions). The residual need not fall monotonically (the dropped E G E term),
// and near a slow closed-loop pole it reaches its floor while X still moves (h2_optimal's filter
// ARE: residual 8e-16 with steps of 6e-5 ||X|| to come), so every step is taken and the iterate
// whose own step (the Newton estimate of its error) was smallest is kept. Stops two steps after
// that iterate without a smaller step once its residual is below 1e-12, at a residual below
// 1e-18, or after `max_steps`. An iterate counts only when A - G X is stable (an overshoot can
// land on the solution with a slow pole mirrored): judged on the Schur form of each full step;
// refine_care judges the result. Measured behaviour: docs/numerics.md.
template <class Factor>
NewtonPass newton(const FactoredAre& are, const LongMat& X0, int max_steps, const detail::CareNewtonOptions& options) {
    constexpr long double floor = 1e-12L;  // residuals below it wander (the rounding of the terms)
    NewtonPass pass;
    LongMat X = X0, R, next_R, E;
    long double relative = are.residual(X, R);
    pass.initial_relative = pass.best_relative = relative;
    pass.best = X;
    std::shared_ptr<const Factor> factor;
    // factored_at_X: `factor` is the Schur form at X (a full step), else the step is a simplified
    // one on an older form (when `reuse`). correction: ||E||_F of the last step taken;
    // best_correction: the smallest step taken from an iterate, that iterate being `best`.
    bool factored_at_X = false, reuse = false, contracted = false;
    long double correction = -1.0L, best_correction = std::numeric_limits<long double>::infinity();
    int since_best = 0;
    while (pass.steps < max_steps) {
        if (!factored_at_X && !reuse) {
            factor = are.newton_operator<Factor>(X);
            ++pass.factorizations;
            factored_at_X = true;
            if (!stable(*factor)) {
                if (pass.steps == 0) pass.start_stabilizing = false;
                else pass.unstable_iterate = true;
                break;
            }
        }
        if (!(relative > 1e-18L)) {  // converged to extended precision
            pass.best = X;
            pass.best_relative = relative;
            break;
        }
        const bool simplified = !factored_at_X;
        const bool solved = factor->solve(-R, E);
        const long double next_correction = solved ? E.norm() : 0.0L;
        LongMat next = solved ? symmetric_part(X + E) : X;
        const long double next_relative = solved ? are.residual(next, next_R) : 0.0L;
        const bool finite = solved && std::isfinite(static_cast<double>(next_relative));
        if (simplified) {
            // Kept while it contracts the corrections (the residual alone does not tell: near
            // the slow closed-loop pole it sits at its floor while X still moves by 1e-5,
            // docs/numerics.md), and at the floor once it has.
            const bool contracts = next_correction <= options.simplified_contraction * correction;
            if (!(finite && (contracts || (contracted && relative < floor)))) {
                reuse = contracted = false;  // the same step again, as a full step on the Schur form at X
                continue;
            }
            contracted = contracted || contracts;
        } else if (finite && options.simplified) {
            reuse = correction < 0.0L ? next_relative <= options.simplified_after * relative
                                      : next_correction <= options.simplified_after * correction;
        }
        if (!finite) break;
        // X is ranked by the step taken from it (the Newton estimate of its error).
        if (next_correction < best_correction) {
            pass.best = X;
            pass.best_relative = relative;
            best_correction = next_correction;
            since_best = 0;
        } else {
            ++since_best;
        }
        if (pass.best_relative < floor && since_best >= 2) break;
        X.swap(next);
        R.swap(next_R);
        relative = next_relative;
        correction = next_correction;
        factored_at_X = false;
        ++pass.steps;
    }
    return pass;
}

}  // namespace

namespace detail {

bool solve_newton_operator(const LongMat& S, const LongMat& C, LongMat& E, bool& long_double) {
    const FinalOperator op(S, false);
    const bool solved = op.solve(C, E);
    long_double = op.used_long_double();
    return solved;
}

bool has_refined_factorization(const Mat& A, const Mat& P, const Mat& N, const Mat& M, const Mat& X) {
    return newton_operator_cache().find(A, P, N, M, X) != nullptr;
}

CareRefinement refine_care(const Mat& A, const Mat& P, const Mat& N, const Mat& M, const Mat& X0, int max_steps,
                           const CareNewtonOptions& options, CareRefinementWork* work) {
    const FactoredAre are(A, P, N, M);
    const LongMat start = symmetric_part(lift(X0));
    CareRefinementWork counts;
    CareRefinement out;
    // The steps on double-precision Schur forms, judged at the end on the long-double Schur form
    // of A - G X at the returned X (which care_derivatives reuses). If that form, or one of the
    // steps' own, says the closed loop is not stable (or the start's does), the refinement is
    // repeated on long-double Schur forms, each iterate judged on its own (where a slow pole
    // near 0 is resolved, docs/numerics.md).
    std::shared_ptr<const FinalOperator> final_factor;
    bool judged = false;
    if (options.double_steps) {
        const NewtonPass pass = newton<DoubleLyapunov>(are, start, max_steps, options);
        counts.double_factorizations += pass.factorizations;
        if (pass.start_stabilizing && !pass.unstable_iterate) {
            out.X = pass.best.cast<double>();
            final_factor = std::make_shared<const FinalOperator>(are.operator_matrix(lift(out.X)), options.long_double_judgment);
            ++(options.long_double_judgment ? counts.long_double_factorizations : counts.double_factorizations);
            if (final_factor->stable()) {
                out.initial_residual = static_cast<double>(pass.initial_relative);
                out.residual = static_cast<double>(pass.best_relative);
                out.steps = pass.steps;
                judged = true;
            }
        }
    }
    if (!judged) {
        counts.repeated_in_long_double = options.double_steps;
        CareNewtonOptions reference = options;
        reference.simplified = false;  // every iterate judged on its own long-double Schur form
        const NewtonPass pass = newton<LongLyapunov>(are, start, max_steps, reference);
        counts.long_double_factorizations += pass.factorizations;
        out.initial_residual = static_cast<double>(pass.initial_relative);
        out.residual = static_cast<double>(pass.best_relative);
        out.steps = pass.steps;
        out.start_stabilizing = pass.start_stabilizing;
        out.X = pass.best.cast<double>();
        final_factor.reset();
        if (pass.start_stabilizing) {
            final_factor = std::make_shared<const FinalOperator>(are.operator_matrix(lift(out.X)), true);
            ++counts.long_double_factorizations;
        }
    }
    if (final_factor && final_factor->ok()) newton_operator_cache().store({A, P, N, M, out.X, final_factor});
    if (work) *work = counts;
    return out;
}

}  // namespace detail

CareRefinement refine_care(const Mat& A, const Mat& P, const Mat& N, const Mat& M, const Mat& X0, int max_steps) {
    return detail::refine_care(A, P, N, M, X0, max_steps, detail::CareNewtonOptions{});
}

std::vector<Mat> care_derivatives(const Mat& A, const Mat& P, const Mat& N, const Mat& M, const Mat& X,
                                  const std::vector<CareDirection>& directions) {
    // The zero-skip below would hide a NaN or Inf in X, P, N or M that an exactly-zero direction
    // matrix multiplies (0 * inf gave NaN before the skip): refused here, by name.
    for (const auto& [name, matrix] : {std::pair<const char*, const Mat*>{"X", &X}, {"P", &P}, {"N", &N}, {"M", &M}})
        detail::require_finite("care_derivatives", name, *matrix);
    const FactoredAre are(A, P, N, M);
    const LongMat x = lift(X), m = lift(M), xp = x * are.p, xn = are.n.size() > 0 ? LongMat(x * are.n) : LongMat();
    std::shared_ptr<const FinalOperator> factor = newton_operator_cache().find(A, P, N, M, X);
    if (!factor) factor = std::make_shared<const FinalOperator>(are.operator_matrix(x), false);
    const Eigen::Index size = x.rows();
    std::vector<Mat> out;
    out.reserve(directions.size());
    // A direction's term is skipped where its matrix is empty or exactly zero (a design variable
    // that moves B2 but not A, as actuator positions on a modal plant): its long-double product
    // would add exact zeros (x87 products, slow for their few instructions; measured with perf).
    auto present = [](const Mat& d) { return d.size() > 0 && !d.isZero(0.0); };
    for (const CareDirection& dir : directions) {
        // dA'X + X dA - X dG X + dQ with X dG X = (X dP)(X P)' + (X P)(X dP)' - (X dN)(X N)' - (X N)(X dN)'.
        LongMat half = LongMat::Zero(size, size);  // rhs = half + half'
        if (present(dir.dA)) half.noalias() += lift(dir.dA).transpose() * x;
        if (present(dir.dP)) half.noalias() -= (x * lift(dir.dP)) * xp.transpose();
        if (present(dir.dN)) half.noalias() += (x * lift(dir.dN)) * xn.transpose();
        if (present(dir.dM)) half.noalias() += lift(dir.dM) * m.transpose();
        LongMat dX;
        if (!factor->solve(-(half + half.transpose()), dX)) {
            if (!factor->factored())
                throw NumericalError("lyapunov_schur_failed",
                                     "flexloc::control::care_derivatives: no real Schur form of A - G X (double or long double)");
            throw NumericalError("lyapunov_singular",
                                 "flexloc::control::care_derivatives: A - G X has eigenvalues with lambda_i + lambda_j ~ 0");
        }
        out.push_back(dX.cast<double>());
    }
    return out;
}

}  // namespace flexloc::control
