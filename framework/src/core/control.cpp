// Exact control numerics of the SDK (flexloc/control.hpp) on top of SLICOT 5.0.
//
// Every routine validates shapes and finiteness first (a shape error is a programming error:
// flexloc::Error; a failed numerical condition: flexloc::NumericalError with a condition name),
// copies its inputs into Fortran-ordered work arrays (Eigen is column-major already), calls
// SLICOT, turns INFO into a named condition, and checks what SLICOT returned.
#include "flexloc/control.hpp"

#include "core/schur_solvers.hpp"
#include "core/slicot.hpp"
#include "flexloc/double_double.hpp"
#include "flexloc/errors.hpp"

#include <fmt/format.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <memory>
#include <string>
#include <vector>

namespace flexloc::control {

namespace {

using detail::balance_diagonally;
using detail::SchurFactor;
using detail::solve_quasi_triangular_lyapunov;
using slicot::fortran_int;
using slicot::fortran_logical;

constexpr double machine_epsilon = std::numeric_limits<double>::epsilon();
// Relative asymmetry ||X - X'||_F / ||X||_F above which a returned "symmetric" solution is
// rejected: far above the roundoff of a backward-stable solver, far below a wrong solution.
const double symmetry_tolerance = std::sqrt(machine_epsilon);

// "Stable" means max Re(lambda) < -stability_margin(A): eigenvalues within a small multiple of
// the QR algorithm's roundoff (eps ||A||) of the imaginary axis count as unstable, so a
// numerically marginal closed loop is never accepted as stable by the sign of roundoff.
double stability_margin(const Mat& A) { return 100.0 * machine_epsilon * A.norm(); }

fortran_int to_fortran(Eigen::Index value) {
    if (value > static_cast<Eigen::Index>(std::numeric_limits<fortran_int>::max()))
        throw Error(fmt::format("flexloc::control: dimension {} exceeds the Fortran INTEGER range", value));
    return static_cast<fortran_int>(value);
}

// Leading dimension of a Fortran array with `rows` rows (LAPACK wants at least 1).
fortran_int leading_dimension(Eigen::Index rows) { return to_fortran(std::max<Eigen::Index>(1, rows)); }

std::string shape(const Mat& M) { return fmt::format("{}x{}", M.rows(), M.cols()); }

void require_shape(const char* function, const char* name, const Mat& M, Eigen::Index rows, Eigen::Index cols) {
    if (M.rows() != rows || M.cols() != cols)
        throw Error(fmt::format("flexloc::control::{}: {} is {}, expected {}x{}", function, name, shape(M), rows, cols));
}

void require_square(const char* function, const char* name, const Mat& M) {
    if (M.rows() != M.cols())
        throw Error(fmt::format("flexloc::control::{}: {} is {}, must be square", function, name, shape(M)));
}

void require_finite(const char* function, const char* name, const Mat& M) {
    if (!M.allFinite())
        throw NumericalError("non_finite_input",
                             fmt::format("flexloc::control::{}: {} contains NaN or Inf", function, name));
}

double relative_asymmetry(const Mat& M) {
    const double size = M.norm();
    if (size == 0.0) return 0.0;
    return (M - M.transpose()).norm() / size;
}

// Inputs documented as symmetric: roundoff-level asymmetry is fine (we use the symmetric part),
// anything larger is a caller's bug, not a numerical condition.
void require_symmetric(const char* function, const char* name, const Mat& M) {
    const double asymmetry = relative_asymmetry(M);
    if (asymmetry > symmetry_tolerance)
        throw Error(fmt::format("flexloc::control::{}: {} must be symmetric (||{} - {}'||/||{}|| = {:.3g})", function,
                                name, name, name, name, asymmetry));
}

void symmetrize(Mat& M) {
    // In place: M = (M + M') / 2 without an aliasing temporary.
    const Eigen::Index n = M.rows();
    for (Eigen::Index j = 0; j < n; ++j)
        for (Eigen::Index i = j + 1; i < n; ++i) {
            const double mean = 0.5 * (M(i, j) + M(j, i));
            M(i, j) = mean;
            M(j, i) = mean;
        }
}

// max Re over eigenvalues given as separate real parts (SLICOT's WR arrays).
double max_real_part(const double* real_parts, Eigen::Index count) {
    double largest = -std::numeric_limits<double>::infinity();
    for (Eigen::Index i = 0; i < count; ++i) largest = std::max(largest, real_parts[i]);
    return largest;
}

// min |lambda_i + lambda_j| over the eigenvalues wr + i wi: how close A X + X A' is to singular.
double min_eigenvalue_pair_sum(const Vec& wr, const Vec& wi) {
    double closest = std::numeric_limits<double>::infinity();
    for (Eigen::Index i = 0; i < wr.size(); ++i)
        for (Eigen::Index j = i; j < wr.size(); ++j)
            closest = std::min(closest, std::abs(std::complex<double>(wr[i] + wr[j], wi[i] + wi[j])));
    return closest;
}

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

// The three checks a returned CARE solution must pass (see control.hpp).
// `abscissa`/`size`, when given (finite), are the closed-loop spectral abscissa and the scale it
// was computed at (another route than eig(closed_loop_A)); otherwise eig(closed_loop_A) is used.
void check_care_solution(Mat& X, const Mat& closed_loop_A, const char* function, double margin_factor = 100.0,
                         double given_abscissa = std::numeric_limits<double>::quiet_NaN(), double given_size = 0.0) {
    if (!X.allFinite())
        throw NumericalError("care_no_stabilizing_solution",
                             fmt::format("flexloc::control::{}: solution check 'finite' failed: X contains NaN or Inf",
                                         function));
    const double asymmetry = relative_asymmetry(X);
    if (asymmetry > symmetry_tolerance)
        throw NumericalError("care_no_stabilizing_solution",
                             fmt::format("flexloc::control::{}: solution check 'symmetric' failed: "
                                         "||X - X'||_F / ||X||_F = {:.3g} > {:.3g}",
                                         function, asymmetry, symmetry_tolerance));
    symmetrize(X);
    if (!closed_loop_A.allFinite())
        throw NumericalError("care_no_stabilizing_solution",
                             fmt::format("flexloc::control::{}: solution check 'stabilizing' failed: the closed-loop "
                                         "matrix is not finite",
                                         function));
    const bool given = !std::isnan(given_abscissa);
    const double abscissa = given ? given_abscissa : spectral_abscissa(closed_loop_A),
                 margin = given ? margin_factor * machine_epsilon * given_size
                                : margin_factor / 100.0 * stability_margin(closed_loop_A);
    if (!(abscissa < -margin))
        throw NumericalError("care_no_stabilizing_solution",
                             fmt::format("flexloc::control::{}: solution check 'stabilizing' failed: "
                                         "max Re(lambda(closed loop)) = {:.6g} >= -{:.3g}",
                                         function, abscissa, margin));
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

Mat care(const Mat& A, const Mat& G, const Mat& Q) {
    constexpr const char* function = "care";
    require_square(function, "A", A);
    const Eigen::Index n = A.rows();
    require_shape(function, "G", G, n, n);
    require_shape(function, "Q", Q, n, n);
    require_finite(function, "A", A);
    require_finite(function, "G", G);
    require_finite(function, "Q", Q);
    require_symmetric(function, "G", G);
    require_symmetric(function, "Q", Q);
    if (n == 0) return Mat(0, 0);

    Mat a = A;
    Mat g = 0.5 * (G + G.transpose());
    Mat x = 0.5 * (Q + Q.transpose());  // Q on entry, X on exit
    Mat s(2 * n, 2 * n), u(2 * n, 2 * n);
    Vec wr(2 * n), wi(2 * n);
    std::vector<fortran_int> iwork(static_cast<std::size_t>(2 * n));
    std::vector<fortran_logical> bwork(static_cast<std::size_t>(2 * n));
    // Documented minimum max(2, 6N); DGEES on the 2N Hamiltonian runs blocked with more.
    std::vector<double> dwork(static_cast<std::size_t>(std::max<Eigen::Index>(2, 6 * n + 2 * n * 40)));

    const fortran_int fn = to_fortran(n), ld = leading_dimension(n), ld2 = leading_dimension(2 * n);
    const fortran_int ldwork = to_fortran(static_cast<Eigen::Index>(dwork.size()));
    const char dico = 'C', hinv = 'D' /* not used for DICO = 'C' */, uplo = 'U', scal = 'G', sort = 'S';
    double rcond = 0.0;
    fortran_int info = 0;
    slicot::clear_argument_error();
    sb02md_(&dico, &hinv, &uplo, &scal, &sort, &fn, a.data(), &ld, g.data(), &ld, x.data(), &ld, &rcond, wr.data(),
            wi.data(), s.data(), &ld2, u.data(), &ld2, iwork.data(), dwork.data(), &ldwork, bwork.data(), &info, 1, 1,
            1, 1, 1);
    slicot::check_arguments("SB02MD", info);
    switch (info) {
        case 0: break;
        case 2:
        case 3:
            throw NumericalError("care_schur_failed",
                                 fmt::format("flexloc::control::care: SB02MD: the Hamiltonian could not be {} "
                                             "(INFO = {})",
                                             info == 2 ? "reduced to real Schur form" : "reordered", info));
        case 4:
            throw NumericalError("care_no_stabilizing_solution",
                                 "flexloc::control::care: SB02MD: the Hamiltonian has fewer than N stable eigenvalues "
                                 "(eigenvalues on the imaginary axis: (A, G) not stabilizable or (Q, A) not "
                                 "detectable there)");
        case 5:
            throw NumericalError("care_no_stabilizing_solution",
                                 fmt::format("flexloc::control::care: SB02MD: U11 of the stable invariant subspace is "
                                             "singular (rcond = {:.3g}): (A, G) is not stabilizable",
                                             rcond));
        default:
            throw NumericalError("care_failed", fmt::format("flexloc::control::care: SB02MD: INFO = {}", info));
    }
    const Mat closed_loop_A = A - G * x;
    check_care_solution(x, closed_loop_A, function);
    return x;
}

namespace {

// SB02OD on the extended pencil of A'X + XA - (XB + L) R^-1 (B'X + L') + Q = 0 (the inputs are
// checked by `care`). `symplectic` = k applies X = 4^k X~ (see `care`).
Mat care_extended_pencil(const Mat& A, const Mat& B, const Mat& Q, const Mat& R, const Mat& L, double margin_factor,
                         int symplectic);
// The same equation from the stable invariant subspace of its Hamiltonian in long double.
Mat care_hamiltonian_long_double(const Mat& A, const Mat& B, const Mat& Q, const Mat& R, const Mat& L,
                                 double margin_factor);

}  // namespace

Mat care(const Mat& A, const Mat& B, const Mat& Q, const Mat& R, const Mat& L, double margin_factor) {
    constexpr const char* function = "care";
    require_square(function, "A", A);
    const Eigen::Index n = A.rows();
    require_shape(function, "B", B, n, B.cols());
    const Eigen::Index m = B.cols();
    require_shape(function, "Q", Q, n, n);
    require_shape(function, "R", R, m, m);
    if (L.size() != 0) require_shape(function, "L", L, n, m);
    require_finite(function, "A", A);
    require_finite(function, "B", B);
    require_finite(function, "Q", Q);
    require_finite(function, "R", R);
    require_finite(function, "L", L);
    require_symmetric(function, "Q", Q);
    require_symmetric(function, "R", R);
    if (n == 0) return Mat(0, 0);
    try {
        return care_extended_pencil(A, B, Q, R, L, margin_factor, 0);
    } catch (const NumericalError& first) {
        if (first.condition() != "care_no_stabilizing_solution") throw;
        // Retry with the symplectic scaling X = 4^k X~ that balances the pencil's B and Q blocks:
        // A'X~ + X~A - (X~ B 2^k + L 2^-k) R^-1 (.)' + Q 4^-k = 0 has the same Hamiltonian
        // eigenvalues and X exactly 4^k X~. With tiny sensor noise the filter ARE's pencil has
        // ||B|| ~ 1e8 next to ||Q|| ~ 1e2 and a Hamiltonian pair close to 0 (+-1.3e-4 on the
        // Sec. 6.1 beam, rate sensors' zero at s = 0); QZ on the unbalanced pencil perturbs that
        // near-double eigenvalue by ~sqrt(eps ||pencil||) into a complex pair at Re ~ 1e-10, so
        // SB02OD counted N +- 1 stable eigenvalues (INFO = 5) or the closed loop failed the margin
        // at random gammas. Only a failed first attempt is retried: solutions that passed are
        // unchanged.
        double bn = 0.0;  // ||B|| after the input equilibration of care_extended_pencil
        for (Eigen::Index i = 0; i < m; ++i)
            bn += B.col(i).squaredNorm() / (R(i, i) != 0.0 ? std::abs(R(i, i)) : 1.0);
        bn = std::sqrt(bn);
        const double qn = Q.norm();
        const int k = bn > 0.0 && qn > 0.0 ? static_cast<int>(std::lround(std::log(qn / bn) / (1.5 * std::log(4.0)))) : 0;
        std::string retries;
        if (k != 0) {
            try {
                return care_extended_pencil(A, B, Q, R, L, margin_factor, k);
            } catch (const NumericalError& second) {
                if (second.condition() != "care_no_stabilizing_solution") throw;
                retries = fmt::format("; retried with X = 4^{} X~ (balanced pencil): {}", k, second.what());
            }
        }
        // Last resort: the Hamiltonian's stable eigenvectors in long double (eps 1e-19). On the
        // Sec. 6.1 beam at (0.497, 0.495) the filter ARE's pair near 0 is +-3.8e-5 and both
        // SB02OD attempts fail (INFO = 4) at every gamma from 2.7 to 1e5; in long double the pair
        // comes out +-3.833e-5, paired to four digits.
        try {
            return care_hamiltonian_long_double(A, B, Q, R, L, margin_factor);
        } catch (const NumericalError& third) {
            throw NumericalError(third.condition(), fmt::format("{}{}; retried on the Hamiltonian in long double: {}",
                                                                first.what(), retries, third.what()));
        }
    }
}

namespace {

Mat care_extended_pencil(const Mat& A, const Mat& B, const Mat& Q, const Mat& R, const Mat& L, double margin_factor,
                         int symplectic) {
    constexpr const char* function = "care";
    const Eigen::Index n = A.rows();
    const Eigen::Index m = B.cols();
    const bool has_cross_term = L.size() != 0 && !L.isZero(0.0);

    // Equilibrate the inputs, u = S u~ with S = diag(|R_ii|^-1/2): (B S, S R S, L S) has the same
    // X exactly (the quadratic term (XB + L) R^-1 (B'X + L') is invariant) and a unit-diagonal
    // R. SB02OD's extended pencil loses accuracy roughly like 1/min R_ii without it (scalar
    // CARE with r = 1e-10: relative error 4e-8 unscaled, 4e-11 scaled).
    Vec input_scale = Vec::Ones(m);
    for (Eigen::Index i = 0; i < m; ++i)
        if (R(i, i) != 0.0) input_scale[i] = 1.0 / std::sqrt(std::abs(R(i, i)));
    Mat a = A;
    Mat b = B * input_scale.asDiagonal();
    Mat q = 0.5 * (Q + Q.transpose());
    Mat r = input_scale.asDiagonal() * (0.5 * (R + R.transpose())) * input_scale.asDiagonal();
    Mat l = has_cross_term ? Mat(L * input_scale.asDiagonal()) : Mat::Zero(1, 1);
    // Copies for the closed-loop check below (SB02OD works on b, r, l in place).
    const Mat scaled_B = b, scaled_L = l;
    // X = 4^k X~ (exact powers of two): B 2^k, L 2^-k, Q 4^-k.
    const double root = std::ldexp(1.0, symplectic);
    if (symplectic != 0) {
        b *= root;
        q /= root * root;
        if (has_cross_term) l /= root;
    }
    // Scale of the extended pencil [A 0 B; Q A' L; L' B' R] that QZ works on (R has unit diagonal).
    const double pencil_size = std::sqrt(2.0 * a.squaredNorm() + 2.0 * b.squaredNorm() + q.squaredNorm() + r.squaredNorm());

    // R^-1 is only needed for the closed-loop check (R may be indefinite, e.g. in H-infinity
    // problems). A singular R has no closed-loop formula: refuse it up front.
    const Eigen::FullPivLU<Mat> r_factor(r);
    if (m > 0 && !r_factor.isInvertible())
        throw NumericalError("care_singular_r", fmt::format("flexloc::control::care: R ({}x{}) is singular", m, m));
    Mat x(n, n);
    Vec alfar(2 * n), alfai(2 * n), beta(2 * n);
    const Eigen::Index pencil = 2 * n + m;
    Mat s(pencil, pencil), t(pencil, 2 * n), u(2 * n, 2 * n);
    std::vector<fortran_int> iwork(static_cast<std::size_t>(std::max<Eigen::Index>({1, m, 2 * n})));
    std::vector<fortran_logical> bwork(static_cast<std::size_t>(2 * n));
    // Documented minimum max(7(2N+1)+16, 16N, 2N+M, 3M); the QZ steps run faster with more.
    const Eigen::Index minimum_work = std::max<Eigen::Index>({7 * (2 * n + 1) + 16, 16 * n, 2 * n + m, 3 * m});
    std::vector<double> dwork(static_cast<std::size_t>(minimum_work + 64 * pencil));

    const fortran_int fn = to_fortran(n), fm = to_fortran(m), p_unused = 0;
    const fortran_int ldn = leading_dimension(n), ldr = leading_dimension(m);
    const fortran_int ldl = has_cross_term ? leading_dimension(n) : 1;
    const fortran_int lds = leading_dimension(pencil), ldu = leading_dimension(2 * n);
    const fortran_int ldwork = to_fortran(static_cast<Eigen::Index>(dwork.size()));
    // JOBB = 'B': B and R are given and R is never inverted (the point of this overload).
    const char dico = 'C', jobb = 'B', fact = 'N', uplo = 'U', jobl = has_cross_term ? 'N' : 'Z', sort = 'S';
    const double tolerance = 0.0;  // SLICOT default: machine epsilon
    double rcond = 0.0;
    fortran_int info = 0;
    slicot::clear_argument_error();
    sb02od_(&dico, &jobb, &fact, &uplo, &jobl, &sort, &fn, &fm, &p_unused, a.data(), &ldn, b.data(), &ldn, q.data(),
            &ldn, r.data(), &ldr, l.data(), &ldl, &rcond, x.data(), &ldn, alfar.data(), alfai.data(), beta.data(),
            s.data(), &lds, t.data(), &lds, u.data(), &ldu, &tolerance, iwork.data(), dwork.data(), &ldwork,
            bwork.data(), &info, 1, 1, 1, 1, 1, 1);
    slicot::check_arguments("SB02OD", info);
    switch (info) {
        case 0: break;
        case 1:
            throw NumericalError("care_failed",
                                 "flexloc::control::care: SB02OD: the extended matrix pencil is singular "
                                 "(INFO = 1)");
        case 2:
        case 3:
            throw NumericalError("care_schur_failed",
                                 fmt::format("flexloc::control::care: SB02OD: the QZ algorithm {} (INFO = {})",
                                             info == 2 ? "failed" : "could not reorder the eigenvalues", info));
        case 4:
        case 5:
            throw NumericalError("care_no_stabilizing_solution",
                                 fmt::format("flexloc::control::care: SB02OD: the pencil has no N-dimensional stable "
                                             "deflating subspace (INFO = {})",
                                             info));
        case 6:
            throw NumericalError("care_no_stabilizing_solution",
                                 fmt::format("flexloc::control::care: SB02OD: Y1 of the stable deflating subspace is "
                                             "singular (rcond = {:.3g}): (A, B) is not stabilizable",
                                             rcond));
        default:
            throw NumericalError("care_failed", fmt::format("flexloc::control::care: SB02OD: INFO = {}", info));
    }
    if (symplectic != 0) x *= root * root;
    // Closed loop A - B K with the optimal gain K = R^-1 (B'X + L'), identical in the scaled
    // inputs; the (scaled) R^-1 is applied by a pivoted LU solve, never formed.
    Mat gain_rhs = scaled_B.transpose() * x;
    if (has_cross_term) gain_rhs += scaled_L.transpose();
    const Mat closed_loop_A = A - scaled_B * r_factor.solve(gain_rhs);
    // 'stabilizing' is judged on the closed-loop spectrum SB02OD computed by QZ on the
    // (equilibrated) extended pencil, the first N of (ALFAR + i ALFAI) / BETA: forming
    // A - B R^-1 (B'X + L') and taking its eigenvalues loses them to eps ||A_cl||, which a filter
    // ARE with tiny sensor noise makes ~1e9 (its genuine slow pole ~-5e-6 came out as +3e-6).
    double pencil_abscissa = -std::numeric_limits<double>::infinity();
    for (Eigen::Index i = 0; i < n; ++i)
        pencil_abscissa = std::max(pencil_abscissa, beta[i] != 0.0 ? alfar[i] / beta[i] : std::numeric_limits<double>::infinity());
    check_care_solution(x, closed_loop_A, function, margin_factor, pencil_abscissa, pencil_size);
    return x;
}

Mat care_hamiltonian_long_double(const Mat& A, const Mat& B, const Mat& Q, const Mat& R, const Mat& L,
                                 double margin_factor) {
    constexpr const char* function = "care";
    using LMat = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;
    using LCVec = Eigen::Matrix<std::complex<long double>, Eigen::Dynamic, 1>;
    const Eigen::Index n = A.rows(), m = B.cols();
    const LMat a = A.cast<long double>(), b = B.cast<long double>();
    const LMat l = L.size() != 0 ? LMat(L.cast<long double>()) : LMat::Zero(n, m);
    const Eigen::FullPivLU<LMat> r(LMat((0.5 * (R + R.transpose())).cast<long double>()));
    // A'X + XA - X G X + Q~ = 0 with A~ = A - B R^-1 L', G = B R^-1 B', Q~ = Q - L R^-1 L'.
    const LMat a_bar = a - b * r.solve(LMat(l.transpose()));
    LMat g = b * r.solve(LMat(b.transpose()));
    LMat q = (0.5 * (Q + Q.transpose())).cast<long double>() - l * r.solve(LMat(l.transpose()));
    g = (0.5L * (g + g.transpose())).eval();
    q = (0.5L * (q + q.transpose())).eval();
    // X = alpha X~ with alpha = sqrt(||Q~|| / ||G||) balances the Hamiltonian's off-diagonal blocks.
    const long double gn = g.norm(), qn = q.norm();
    const long double alpha = gn > 0.0L && qn > 0.0L ? std::sqrt(qn / gn) : 1.0L;
    LMat H(2 * n, 2 * n);
    H << a_bar, -alpha * g, -q / alpha, -a_bar.transpose();
    const Eigen::EigenSolver<LMat> es(H, true);
    if (es.info() != Eigen::Success)
        throw NumericalError("care_schur_failed", "flexloc::control::care: the long-double Hamiltonian eigensolver failed");
    const auto& lambda = es.eigenvalues();
    Eigen::Index stable = 0;
    double abscissa = -std::numeric_limits<double>::infinity();
    for (Eigen::Index i = 0; i < 2 * n; ++i)
        if (lambda[i].real() < 0.0L) {
            ++stable;
            abscissa = std::max(abscissa, static_cast<double>(lambda[i].real()));
        }
    if (stable != n)
        throw NumericalError("care_no_stabilizing_solution",
                             fmt::format("flexloc::control::care: the Hamiltonian (long double) has {} eigenvalues with "
                                         "Re < 0, not N = {}", stable, n));
    // Real basis of the stable invariant subspace: Re and Im of one vector of each complex pair.
    LMat U(2 * n, n);
    Eigen::Index column = 0;
    for (Eigen::Index i = 0; i < 2 * n; ++i) {
        if (!(lambda[i].real() < 0.0L) || lambda[i].imag() < 0.0L) continue;
        const LCVec v = es.eigenvectors().col(i);
        U.col(column++) = v.real();
        if (lambda[i].imag() > 0.0L) U.col(column++) = v.imag();
    }
    if (column != n)
        throw NumericalError("care_no_stabilizing_solution",
                             "flexloc::control::care: the long-double Hamiltonian's stable eigenvalues are not in conjugate pairs");
    const Eigen::FullPivLU<LMat> u1(LMat(U.topRows(n).transpose()));
    if (!u1.isInvertible())
        throw NumericalError("care_no_stabilizing_solution",
                             "flexloc::control::care: U1 of the long-double Hamiltonian's stable subspace is singular");
    LMat x_ld = alpha * LMat(u1.solve(LMat(U.bottomRows(n).transpose()))).transpose();
    x_ld = (0.5L * (x_ld + x_ld.transpose())).eval();
    // Eigenvectors of a near-double eigenvalue pair can be poor (its two vectors are nearly
    // parallel), and with imaginary-axis eigenvalues the count may still come out N: an X whose
    // relative residual (in long double) is not small is refused, not returned. Measured: 5e-19 ..
    // 2e-18 on a 10-mode rate-sensor filter ARE (test_control.cpp), 9e-15 .. 3e-13 for the
    // Sec. 6.1 beam's filter ARE, 1.8e-8 and 1.2e-3 for X-AREs below their threshold.
    const LMat xgx = x_ld * g * x_ld;
    const long double residual = (a_bar.transpose() * x_ld + x_ld * a_bar - xgx + q).norm() /
                                 (q.norm() + 2.0L * a_bar.norm() * x_ld.norm() + xgx.norm());
    constexpr long double residual_limit = 1e-10L;
    if (!(residual < residual_limit))
        throw NumericalError("care_no_stabilizing_solution",
                             fmt::format("flexloc::control::care: the long-double Hamiltonian's solution has relative residual "
                                         "{:.3g} (limit {:.0g})", static_cast<double>(residual), static_cast<double>(residual_limit)));
    Mat x = x_ld.cast<double>();
    Mat gain_rhs = B.transpose() * x;
    if (L.size() != 0) gain_rhs += L.transpose();
    const Mat closed_loop_A = A - B * Eigen::FullPivLU<Mat>(0.5 * (R + R.transpose())).solve(gain_rhs);
    // Eigenvalues of H in long double are good to about eps_ld ||H||: that is the margin's scale.
    const double size = static_cast<double>(H.norm()) * static_cast<double>(std::numeric_limits<long double>::epsilon()) /
                        machine_epsilon;
    check_care_solution(x, closed_loop_A, function, margin_factor, abscissa, size);
    return x;
}

}  // namespace


Mat care_long_double(const Mat& A, const Mat& B, const Mat& Q, const Mat& R, const Mat& L, double margin_factor) {
    return care_hamiltonian_long_double(A, B, Q, R, L, margin_factor);
}

double spectral_abscissa(const Mat& A) {
    require_square("spectral_abscissa", "A", A);
    require_finite("spectral_abscissa", "A", A);
    if (A.rows() == 0) return -std::numeric_limits<double>::infinity();
    const Eigen::EigenSolver<Mat> solver(A, /*computeEigenvectors=*/false);
    if (solver.info() != Eigen::Success)
        throw NumericalError("eigenvalues_failed", "flexloc::control::spectral_abscissa: the QR algorithm failed");
    return solver.eigenvalues().real().maxCoeff();
}

double hinf_norm(const Mat& A, const Mat& B, const Mat& C, const Mat& D) {
    constexpr const char* function = "hinf_norm";
    require_square(function, "A", A);
    const Eigen::Index n = A.rows(), m = B.cols(), p = C.rows();
    require_shape(function, "B", B, n, m);
    require_shape(function, "C", C, p, n);
    const bool has_feedthrough = D.size() != 0 && !D.isZero(0.0);
    if (D.size() != 0) require_shape(function, "D", D, p, m);
    require_finite(function, "A", A);
    require_finite(function, "B", B);
    require_finite(function, "C", C);
    require_finite(function, "D", D);
    if (m == 0 || p == 0) return 0.0;
    if (n == 0) return has_feedthrough ? Eigen::JacobiSVD<Mat>(D).singularValues()(0) : 0.0;
    // Stability judged on the balanced A (see h2_squared); AB13DD gets the balanced system too.
    Mat a = A;
    const Vec balance = balance_diagonally(a);
    const double abscissa = spectral_abscissa(a), margin = stability_margin(a);
    if (!(abscissa < -margin))
        throw NumericalError("unstable_system",
                             fmt::format("flexloc::control::hinf_norm: A is not stable, max Re(lambda) = {:.6g} >= "
                                         "-{:.3g}; the H-infinity norm is infinite",
                                         abscissa, margin));

    Mat b = balance.cwiseInverse().asDiagonal() * B, c = C * balance.asDiagonal();
    Mat d = has_feedthrough ? D : Mat::Zero(1, 1);
    double e_unused = 0.0;
    double fpeak[2] = {0.0, 1.0};  // no estimate of the peak frequency
    double gpeak[2] = {0.0, 0.0};
    std::vector<fortran_int> iwork(static_cast<std::size_t>(n));
    // The documented easily computable upper bound of the real and complex workspaces.
    const Eigen::Index real_work = 15 * n * n + p * p + m * m + (6 * n + 3) * (p + m) + 4 * p * m + n * m + 22 * n +
                                   7 * std::min(p, m);
    std::vector<double> dwork(static_cast<std::size_t>(std::max<Eigen::Index>(1, real_work)));
    const Eigen::Index complex_work = (n + m) * (n + p) + 2 * std::min(p, m) + std::max(p, m);
    std::vector<std::complex<double>> cwork(static_cast<std::size_t>(std::max<Eigen::Index>(1, complex_work)));

    const fortran_int fn = to_fortran(n), fm = to_fortran(m), fp = to_fortran(p);
    const fortran_int lda = leading_dimension(n), lde = 1, ldc = leading_dimension(p);
    const fortran_int ldd = has_feedthrough ? leading_dimension(p) : 1;
    const fortran_int ldwork = to_fortran(static_cast<Eigen::Index>(dwork.size()));
    const fortran_int lcwork = to_fortran(static_cast<Eigen::Index>(cwork.size()));
    const char dico = 'C', jobe = 'I', equil = 'S', jobd = has_feedthrough ? 'D' : 'Z';
    // Relative accuracy of the peak gain; the iteration converges quadratically.
    const double tolerance = 1e-10;
    fortran_int info = 0;
    slicot::clear_argument_error();
    ab13dd_(&dico, &jobe, &equil, &jobd, &fn, &fm, &fp, fpeak, a.data(), &lda, &e_unused, &lde, b.data(), &lda,
            c.data(), &ldc, d.data(), &ldd, gpeak, &tolerance, iwork.data(), dwork.data(), &ldwork, cwork.data(),
            &lcwork, &info, 1, 1, 1, 1);
    slicot::check_arguments("AB13DD", info);
    if (info != 0) {
        static constexpr const char* reasons[] = {"", "E is singular", "the QR/QZ eigenvalue algorithm did not converge",
                                                  "the SVD did not converge", "the iteration did not converge"};
        throw NumericalError("hinf_failed", fmt::format("flexloc::control::hinf_norm: AB13DD: {} (INFO = {})",
                                                        info <= 4 ? reasons[info] : "unknown failure", info));
    }
    // GPEAK is coded like FPEAK: the value is GPEAK(1), infinite when GPEAK(2) = 0.
    if (gpeak[1] == 0.0) return std::numeric_limits<double>::infinity();
    return gpeak[0];
}

namespace {

// Derivative k of a design-variable list: an empty list, or an empty matrix in it, means zero.
const Mat* derivative_or_null(const std::vector<Mat>& derivatives, std::size_t k) {
    if (derivatives.empty() || derivatives[k].size() == 0) return nullptr;
    return &derivatives[k];
}

// Work arrays of h2_squared, kept per thread so repeated evaluations do not allocate.
struct GramianWork {
    SchurFactor factor;
    Mat B_schur, C_schur, Xc, Xo, row, product, C_Lc, Lo_Lc, Lo_B;
};

}  // namespace

namespace {

// Mixed-precision iterative refinement of a Gramian: M L + L M' + Q = 0 (M = A, or A' for the
// observability Gramian; transposed says which, for the Schur form A = U S U' already factored).
// The residual is formed in double-double (flexloc/double_double.hpp), the correction
// M E + E M' = -R solved on S in double and accumulated in double-double. Bartels-Stewart is
// backward stable, but for a closed loop with ||A|| ~ 5e9 (low-rank observer gains at sensor
// noise 1e-5) and a pole at -5e-5 its forward error in J reached several percent and varied from
// point to point; each step shrinks the error by about that factor.
// A step is kept only when it at least halves the residual; at most 4 steps; and the loop stops
// without another residual when the correction E is below double precision of L in the original
// (unbalanced, `scale` = D for L_c, D^-1 for L_o) coordinates, ||D E D||_F <= 2^-53 ||D L D||_F:
// it could change L only in its last bits, which J inside a finite-difference stencil cannot
// see, unlike a switch of method. Measured in the balanced coordinates instead, that test stopped
// with L off by 7e-12 (test_double_double.cpp); entrywise (|E_ij| <= 2^-53 |L_ij|) it never
// stopped before the step limit (tiny entries keep gaining digits). On a well-conditioned loop
// this is one kept step (two residuals, two correction solves per Gramian); on the beam
// hinf_exact loop at noise 1e-5 four (E: 5e-2, 2e-7, 2e-14, ...).
DoubleDoubleMat refine_gramian(const Mat& M, const DoubleDoubleMat& Q, const SchurFactor& f, bool transposed,
                               const Mat& first, const Vec& scale, Mat& row) {
    DoubleDoubleMat L{first, {}}, product, next;
    Mat R, next_R, E;
    // L symmetric: M L + L M' = (M L) + (M L)', one compensated product per residual.
    auto residual = [&](const DoubleDoubleMat& X, Mat& out) {
        double_double_product(M, X, product);
        symmetric_residual(product, Q, out);
        return out.norm();
    };
    double norm = residual(L, R);
    for (int step = 0; step < 4 && norm > 0.0; ++step) {
        E.noalias() = -(f.vectors.transpose() * R * f.vectors);
        f.solve_lyapunov(E, transposed, row);
        E = f.vectors * E * f.vectors.transpose();
        symmetrize(E);
        if (!E.allFinite()) break;
        // Below double precision of L in the original (unbalanced) coordinates: no further step.
        const auto original = [&](const Mat& X) { return (scale.asDiagonal() * X * scale.asDiagonal()).norm(); };
        if (original(E) <= 0x1p-53 * original(L.hi)) break;
        next = L;
        add_to_double_double(next, E);
        const double next_norm = residual(next, next_R);
        if (!(next_norm < 0.5 * norm)) break;
        std::swap(L, next);
        std::swap(R, next_R);
        norm = next_norm;
    }
    return L;
}

}  // namespace

H2Result h2_squared(const Mat& A, const Mat& B, const Mat& C, const std::vector<Mat>& dA, const std::vector<Mat>& dB,
                    const std::vector<Mat>& dC) {
    constexpr const char* function = "h2_squared";
    require_square(function, "A", A);
    const Eigen::Index n = A.rows(), m = B.cols(), p = C.rows();
    require_shape(function, "B", B, n, m);
    require_shape(function, "C", C, p, n);
    require_finite(function, "A", A);
    require_finite(function, "B", B);
    require_finite(function, "C", C);

    const std::size_t design_size = std::max({dA.size(), dB.size(), dC.size()});
    for (const auto* list : {&dA, &dB, &dC})
        if (!list->empty() && list->size() != design_size)
            throw Error(fmt::format("flexloc::control::h2_squared: dA, dB, dC have {}, {}, {} entries; each must be "
                                    "empty or have one per design variable",
                                    dA.size(), dB.size(), dC.size()));
    for (std::size_t k = 0; k < design_size; ++k) {
        if (const Mat* d = derivative_or_null(dA, k)) require_shape(function, "dA[k]", *d, n, n);
        if (const Mat* d = derivative_or_null(dB, k)) require_shape(function, "dB[k]", *d, n, m);
        if (const Mat* d = derivative_or_null(dC, k)) require_shape(function, "dC[k]", *d, p, n);
    }

    H2Result result;
    result.gradient = Vec::Zero(static_cast<Eigen::Index>(design_size));
    if (n == 0) {
        result.Lc.resize(0, 0);
        result.Lo.resize(0, 0);
        return result;
    }

    // One real Schur form A = U S U' serves both Gramians (thread_local: no allocation per call
    // once the sizes are known). Its eigenvalues decide stability before anything else.
    // Diagonal balancing first (LAPACK DGEBAL, JOB = 'S'): A_b = D^-1 A D with D a power-of-two
    // diagonal, so exact in floating point; B_b = D^-1 B, C_b = C D leave J unchanged and
    // L_c = D L_c,b D, L_o = D^-1 L_o,b D^-1. QR on A_b resolves eigenvalues to about
    // eps ||A_b|| instead of eps ||A||: an H-infinity closed loop with sensor noise 1e-5 has
    // ||A_c||_F ~ 4e9 from low-rank observer gains and a genuine pole at ~-5e-5, which only the
    // balanced matrix separates from the imaginary axis.
    thread_local GramianWork work;
    thread_local Mat balanced_A, balanced_B, balanced_C;
    thread_local Vec balance;
    balanced_A = A;
    balance = balance_diagonally(balanced_A);
    balanced_B = balance.cwiseInverse().asDiagonal() * B;
    balanced_C = C * balance.asDiagonal();
    work.factor.factor(balanced_A, function);
    const double abscissa = max_real_part(work.factor.wr.data(), n), margin = stability_margin(balanced_A);
    if (!(abscissa < -margin))
        throw NumericalError("closed_loop_unstable",
                             fmt::format("flexloc::control::h2_squared: A is not stable, max Re(lambda) = {:.6g} >= "
                                         "-{:.3g}",
                                         abscissa, margin));
    result.spectral_abscissa = abscissa;

    // A L_c + L_c A' + B B' = 0 (3.21) becomes S Xc + Xc S' = -(U'B)(U'B)' with L_c = U Xc U'.
    work.B_schur.resize(n, m);
    work.B_schur.noalias() = work.factor.vectors.transpose() * balanced_B;
    work.Xc.resize(n, n);
    work.Xc.noalias() = -work.B_schur * work.B_schur.transpose();
    solve_quasi_triangular_lyapunov(work.factor.schur, work.factor.blocks, work.Xc, work.row);

    // A' L_o + L_o A + C'C = 0 becomes S' Xo + Xo S = -(CU)'(CU); solved reversed (see factor()).
    work.C_schur.resize(p, n);
    work.C_schur.noalias() = balanced_C * work.factor.vectors;
    work.Xo.resize(n, n);
    work.Xo.noalias() = -work.C_schur.rowwise().reverse().transpose() * work.C_schur.rowwise().reverse();
    solve_quasi_triangular_lyapunov(work.factor.reversed_schur, work.factor.reversed_blocks, work.Xo, work.row);
    work.Xo = work.Xo.reverse().eval();
    if (!work.Xc.allFinite() || !work.Xo.allFinite())
        throw NumericalError("lyapunov_singular",
                             "flexloc::control::h2_squared: a Gramian is not finite (A nearly singular in the "
                             "Lyapunov sense)");

    // J = trace(C L_c C') = trace((CU) Xc (CU)').
    work.product.resize(p, n);
    work.product.noalias() = work.C_schur * work.Xc;
    result.J = work.product.cwiseProduct(work.C_schur).sum();

    // The Gramians in the (balanced) original coordinates (returned, and used by the gradient).
    work.product.resize(n, n);
    result.Lc.resize(n, n);
    work.product.noalias() = work.factor.vectors * work.Xc;
    result.Lc.noalias() = work.product * work.factor.vectors.transpose();
    symmetrize(result.Lc);
    result.Lo.resize(n, n);
    work.product.noalias() = work.factor.vectors * work.Xo;
    result.Lo.noalias() = work.product * work.factor.vectors.transpose();
    symmetrize(result.Lo);
    // Mixed-precision refinement of both Gramians (refine_gramian), always: on an H-infinity
    // closed loop at sensor noise 1e-5 (||A_b|| / |max Re lambda| ~ 1e14) the double solve was off
    // by percents in J; refining only above a conditioning threshold made J switch method inside a
    // finite-difference stencil (plate_pzt_6_4_hinf at (1.0, 0.4): 4e-5 against 7e-7 always).
    {
        DoubleDoubleMat Qc, Qo;
        double_double_product(balanced_B, {balanced_B.transpose(), {}}, Qc);
        double_double_product(balanced_C.transpose(), {balanced_C, {}}, Qo);
        const DoubleDoubleMat Lc = refine_gramian(balanced_A, Qc, work.factor, false, result.Lc, balance, work.row);
        const DoubleDoubleMat Lo =
            refine_gramian(balanced_A.transpose(), Qo, work.factor, true, result.Lo, balance.cwiseInverse(), work.row);
        result.J = double_double_inner(Qo, Lc);  // trace(C L_c C') = <C'C, L_c>
        result.Lc = Lc.hi;  // hi is hi + lo rounded to double (add_to_double_double renormalizes)
        result.Lo = Lo.hi;
    }
    if (!balance.isOnes(0.0)) {
        result.Lc = balance.asDiagonal() * result.Lc * balance.asDiagonal();
        result.Lo = balance.cwiseInverse().asDiagonal() * result.Lo * balance.cwiseInverse().asDiagonal();
    }
    if (design_size == 0) return result;

    // dJ = trace(L_o (dA L_c + L_c dA' + dB B' + B dB')) + 2 trace(dC L_c C'). With L_o, L_c
    // symmetric each trace is a Frobenius inner product with a matrix formed once:
    //   trace(L_o (dA L_c + L_c dA')) = 2 <dA, L_o L_c>,  trace(L_o (dB B' + B dB')) = 2 <dB, L_o B>,
    //   trace(dC L_c C') = <dC, C L_c>,
    // so each design variable costs O(n^2), not a matrix product.
    if (!dA.empty()) {
        work.Lo_Lc.resize(n, n);
        work.Lo_Lc.noalias() = result.Lo * result.Lc;
    }
    if (!dB.empty()) {
        work.Lo_B.resize(n, m);
        work.Lo_B.noalias() = result.Lo * B;
    }
    if (!dC.empty()) {
        work.C_Lc.resize(p, n);
        work.C_Lc.noalias() = C * result.Lc;
    }
    for (std::size_t k = 0; k < design_size; ++k) {
        double derivative = 0.0;
        if (const Mat* d = derivative_or_null(dA, k)) derivative += d->cwiseProduct(work.Lo_Lc).sum();
        if (const Mat* d = derivative_or_null(dB, k)) derivative += d->cwiseProduct(work.Lo_B).sum();
        if (const Mat* d = derivative_or_null(dC, k)) derivative += d->cwiseProduct(work.C_Lc).sum();
        result.gradient[static_cast<Eigen::Index>(k)] = 2.0 * derivative;
    }
    return result;
}

struct LyapunovSolver::Factor {
    SchurFactor schur;
    // min |lambda_i + lambda_j| against roundoff: the equations are singular when it is ~ 0.
    double closest_pair_sum = 0.0;
    double singular_below = 0.0;
};

LyapunovSolver::LyapunovSolver(const Mat& A) : factor_(std::make_unique<Factor>()) {
    constexpr const char* function = "LyapunovSolver";
    require_square(function, "A", A);
    require_finite(function, "A", A);
    if (A.rows() == 0) return;
    factor_->schur.factor(A, function);
    factor_->closest_pair_sum = min_eigenvalue_pair_sum(factor_->schur.wr, factor_->schur.wi);
    factor_->singular_below = stability_margin(A);
}

LyapunovSolver::~LyapunovSolver() = default;
LyapunovSolver::LyapunovSolver(LyapunovSolver&&) noexcept = default;
LyapunovSolver& LyapunovSolver::operator=(LyapunovSolver&&) noexcept = default;

Eigen::Index LyapunovSolver::size() const { return factor_->schur.schur.rows(); }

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
    // S' Y + Y S = -U'QU, solved on the reversed Schur form.
    Mat Y = -(f.vectors.transpose() * (0.5 * (Q + Q.transpose())) * f.vectors);
    Mat row;
    f.solve_lyapunov(Y, transposed, row);
    Mat X = f.vectors * Y * f.vectors.transpose();
    symmetrize(X);
    if (!X.allFinite())
        throw NumericalError("lyapunov_singular",
                             fmt::format("flexloc::control::{}: the solution is not finite", function));
    return X;
}

Mat LyapunovSolver::solve(const Mat& Q) const { return solve_impl(Q, false); }
Mat LyapunovSolver::solve_transposed(const Mat& Q) const { return solve_impl(Q, true); }

H2Result h2_squared(const ClosedLoop& loop, const std::vector<Mat>& dA, const std::vector<Mat>& dB,
                    const std::vector<Mat>& dC) {
    if (loop.D.size() != 0) {
        require_shape("h2_squared", "D", loop.D, loop.C.rows(), loop.B.cols());
        const double feedthrough = loop.D.cwiseAbs().maxCoeff();
        if (feedthrough != 0.0)
            throw NumericalError("h2_feedthrough",
                                 fmt::format("flexloc::control::h2_squared: the closed loop has a feedthrough "
                                             "(max |D_ij| = {:.3g}); its H2 norm is infinite",
                                             feedthrough));
    }
    return h2_squared(loop.A, loop.B, loop.C, dA, dB, dC);
}

}  // namespace flexloc::control
