// Lyapunov equations of the SDK (flexloc/control.hpp): SLICOT SB03MD for one-off solves, a
// factored Schur form (LyapunovSolver) for many right-hand sides.
#include "flexloc/control.hpp"

#include "core/control_checks.hpp"
#include "core/schur_solvers.hpp"
#include "core/slicot.hpp"
#include "flexloc/errors.hpp"

#include <fmt/format.h>

#include <memory>
#include <vector>

namespace flexloc::control {

using namespace detail;

namespace {

// Workspace of SB03MD (DICO = 'C', JOB = 'X', FACT = 'N'). The documented minimum is
// max(N*N, 3N); DGEES (called inside) runs blocked with about N*(block size + 2) more.
fortran_int sb03md_workspace(Eigen::Index n) { return to_fortran(std::max<Eigen::Index>(1, n * n + 40 * n)); }

// SB03MD with DICO = 'C', JOB = 'X', FACT = 'N', TRANA = 'T': solves A X + X A' = scale C
// (op(A) = A', so op(A)' X + X op(A) is A X + X A'). `a` is overwritten by its Schur form,
// `rhs_then_solution` holds C on entry and the scaled X on exit. Returns SCALE (<= 1, chosen by
// SLICOT to avoid overflow; the caller divides it out).
double solve_with_sb03md(Mat& a, Mat& rhs_then_solution, const char* function) {
    const Eigen::Index size = a.rows();
    const fortran_int n = to_fortran(size), ld = leading_dimension(size);
    Mat vectors(size, size);
    Vec wr(size), wi(size);
    std::vector<double> dwork(static_cast<std::size_t>(sb03md_workspace(size)));
    const fortran_int ldwork = to_fortran(static_cast<Eigen::Index>(dwork.size()));
    const char dico = 'C', job = 'X', fact = 'N', trana = 'T';
    double scale = 1.0, sep = 0.0, ferr = 0.0;  // SEP, FERR are not referenced for JOB = 'X'
    fortran_int iwork_unused = 0, info = 0;      // neither is IWORK
    slicot::clear_argument_error();
    sb03md_(&dico, &job, &fact, &trana, &n, a.data(), &ld, vectors.data(), &ld, rhs_then_solution.data(), &ld, &scale,
            &sep, &ferr, wr.data(), wi.data(), &iwork_unused, dwork.data(), &ldwork, &info, 1, 1, 1, 1);
    slicot::check_arguments("SB03MD", info);
    if (info > 0 && info <= n)
        throw NumericalError("lyapunov_schur_failed",
                             fmt::format("flexloc::control::{}: SB03MD: the QR algorithm did not converge "
                                         "(INFO = {}); no real Schur form of A",
                                         function, info));
    if (info == n + 1)  // SLICOT solved a perturbed equation: refuse it
        throw NumericalError("lyapunov_singular",
                             fmt::format("flexloc::control::{}: SB03MD: A and -A' have (almost) common eigenvalues, "
                                         "min |lambda_i + lambda_j| = {:.3g}; the Lyapunov equation is singular",
                                         function, min_eigenvalue_pair_sum(wr, wi)));
    if (!(scale > 0.0))
        throw NumericalError("lyapunov_singular",
                             fmt::format("flexloc::control::{}: SB03MD returned scale = {} (solution overflows)",
                                         function, scale));
    return scale;
}

// Finish a Lyapunov solution: divide SLICOT's overflow guard SCALE out, make it exactly
// symmetric, and refuse non-finite results.
void finish_lyapunov_solution(Mat& X, double scale, const char* function, const char* what) {
    if (scale != 1.0) X /= scale;
    symmetrize(X);
    if (!X.allFinite())
        throw NumericalError("lyapunov_singular",
                             fmt::format("flexloc::control::{}: the {} is not finite", function, what));
}

}  // namespace

Mat lyapunov(const Mat& A, const Mat& Q) {
    constexpr const char* function = "lyapunov";
    require_square(function, "A", A);
    require_shape(function, "Q", Q, A.rows(), A.rows());
    require_finite(function, "A", A);
    require_finite(function, "Q", Q);
    require_symmetric(function, "Q", Q);
    const Eigen::Index n = A.rows();
    if (n == 0) return Mat(0, 0);

    // C = -Q gives A X + X A' + Q = 0 after dividing by SCALE.
    Mat schur = A;
    Mat X = -0.5 * (Q + Q.transpose());
    const double scale = solve_with_sb03md(schur, X, function);
    finish_lyapunov_solution(X, scale, function, "Lyapunov solution");
    return X;
}

struct LyapunovSolver::Factor {
    SchurFactor schur;
    Mat matrix;    // A as given
    Mat balanced;  // D^-1 A D (Balancing::diagonal only; the Schur form is of A otherwise)
    Vec balance;   // D (Balancing::diagonal only)
    Balancing balancing = Balancing::none;
    // min |lambda_i + lambda_j| against roundoff: the equations are singular when it is ~ 0.
    double closest_pair_sum = 0.0;
    double singular_below = 0.0;
};

LyapunovSolver::LyapunovSolver(const Mat& A, Balancing balancing) : factor_(std::make_unique<Factor>()) {
    constexpr const char* function = "LyapunovSolver";
    require_square(function, "A", A);
    require_finite(function, "A", A);
    Factor& f = *factor_;
    f.matrix = A;
    f.balancing = balancing;
    if (balancing == Balancing::diagonal) {
        f.balanced = A;
        f.balance = balance_diagonally(f.balanced);
    }
    if (A.rows() == 0) return;
    f.schur.factor(balancing == Balancing::diagonal ? f.balanced : A, function);
    f.closest_pair_sum = min_eigenvalue_pair_sum(f.schur.wr, f.schur.wi);
    f.singular_below = stability_margin(A);
}

LyapunovSolver::~LyapunovSolver() = default;
LyapunovSolver::LyapunovSolver(LyapunovSolver&&) noexcept = default;
LyapunovSolver& LyapunovSolver::operator=(LyapunovSolver&&) noexcept = default;

Eigen::Index LyapunovSolver::size() const { return factor_->schur.schur.rows(); }
const Mat& LyapunovSolver::matrix() const { return factor_->matrix; }
Balancing LyapunovSolver::balancing() const { return factor_->balancing; }

double LyapunovSolver::spectral_abscissa() const {
    if (size() == 0) return -std::numeric_limits<double>::infinity();
    return max_real_part(factor_->schur.wr.data(), size());
}

Mat LyapunovSolver::solve_impl(const Mat& Q, bool transposed) const {
    const char* function = transposed ? "LyapunovSolver::solve_transposed" : "LyapunovSolver::solve";
    const Eigen::Index n = size();
    require_shape(function, "Q", Q, n, n);
    require_finite(function, "Q", Q);
    require_symmetric(function, "Q", Q);
    if (n == 0) return Mat(0, 0);
    if (!(factor_->closest_pair_sum > factor_->singular_below))
        throw NumericalError("lyapunov_singular",
                             fmt::format("flexloc::control::{}: A and -A' have (almost) common eigenvalues, "
                                         "min |lambda_i + lambda_j| = {:.3g}; the Lyapunov equation is singular",
                                         function, factor_->closest_pair_sum));
    const SchurFactor& f = factor_->schur;
    // A X + X A' + Q = 0 is S Y + Y S' = -U'QU with X = U Y U'; the transposed equation is
    // S' Y + Y S = -U'QU, solved on the reversed Schur form. With A = D B D^-1 (B balanced):
    // A X + X A' + Q = 0 is B Z + Z B' + D^-1 Q D^-1 = 0 for Z = D^-1 X D^-1, and
    // A' X + X A + Q = 0 is B' Z + Z B + D Q D = 0 for Z = D X D.
    const bool balanced = factor_->balancing == Balancing::diagonal;
    const Vec scale = !balanced ? Vec() : transposed ? factor_->balance : Vec(factor_->balance.cwiseInverse());
    Mat Y = 0.5 * (Q + Q.transpose());
    if (balanced) Y = (scale.asDiagonal() * Y * scale.asDiagonal()).eval();
    Y = -(f.vectors.transpose() * Y * f.vectors);
    Mat row;
    f.solve_lyapunov(Y, transposed, row);
    Mat X = f.vectors * Y * f.vectors.transpose();
    if (balanced) X = (scale.cwiseInverse().asDiagonal() * X * scale.cwiseInverse().asDiagonal()).eval();
    symmetrize(X);
    if (!X.allFinite())
        throw NumericalError("lyapunov_singular",
                             fmt::format("flexloc::control::{}: the solution is not finite", function));
    return X;
}

Mat LyapunovSolver::solve(const Mat& Q) const { return solve_impl(Q, false); }
Mat LyapunovSolver::solve_transposed(const Mat& Q) const { return solve_impl(Q, true); }

namespace detail {
const SchurFactor& LyapunovSolverAccess::schur(const LyapunovSolver& s) { return s.factor_->schur; }
const Vec& LyapunovSolverAccess::balance(const LyapunovSolver& s) { return s.factor_->balance; }
const Mat& LyapunovSolverAccess::balanced(const LyapunovSolver& s) { return s.factor_->balanced; }
}  // namespace detail

}  // namespace flexloc::control
