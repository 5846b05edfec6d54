// Continuous algebraic Riccati equations of the SDK (flexloc/control.hpp): SLICOT SB02MD (G form),
// SB02OD on the extended pencil (B, R, L form) with a symplectic-scaling retry, and the stable
// invariant subspace of the Hamiltonian in long double.
#include "flexloc/control.hpp"

#include "core/control_checks.hpp"
#include "core/schur_solvers.hpp"
#include "core/slicot.hpp"
#include "flexloc/errors.hpp"

#include <fmt/format.h>

#include <Eigen/Eigenvalues>

#include <vector>

namespace flexloc::control {

using namespace detail;

namespace {

// A'X + XA - X G X + Q = 0's inputs: A square, G and Q of its size, all finite, G and Q symmetric.
void require_riccati_inputs(const char* function, const Mat& A, const Mat& G, const Mat& Q) {
    require_square(function, "A", A);
    const Eigen::Index n = A.rows();
    require_shape(function, "G", G, n, n);
    require_shape(function, "Q", Q, n, n);
    require_finite(function, "A", A);
    require_finite(function, "G", G);
    require_finite(function, "Q", Q);
    require_symmetric(function, "G", G);
    require_symmetric(function, "Q", Q);
}

}  // namespace

Mat care(const Mat& A, const Mat& G, const Mat& Q) {
    constexpr const char* function = "care";
    require_riccati_inputs(function, A, G, Q);
    const Eigen::Index n = A.rows();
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

// The largest relative residual care_balanced_hamiltonian returns (see there).
constexpr double balanced_hamiltonian_residual_limit = 1e-8;

Mat care_balanced_hamiltonian(const Mat& A, const Mat& G, const Mat& Q, double margin_factor) {
    constexpr const char* function = "care_balanced_hamiltonian";
    require_riccati_inputs(function, A, G, Q);
    const Eigen::Index n = A.rows();
    if (n == 0) return Mat(0, 0);
    const Mat g = 0.5 * (G + G.transpose());
    Mat H(2 * n, 2 * n);
    H << A, -g, -0.5 * (Q + Q.transpose()), -A.transpose();
    Mat U;
    double abscissa = 0.0, size = 0.0;
    if (!balanced_stable_subspace(H, n, U, abscissa, size))
        throw NumericalError("care_no_stabilizing_solution",
                             fmt::format("flexloc::control::{}: the balanced Hamiltonian has no {}-dimensional stable "
                                         "invariant subspace (DGEES)", function, n));
    // X = U2 U1^-1, i.e. U1' X = U2' (X symmetric).
    const Eigen::PartialPivLU<Mat> u1(U.topRows(n).transpose());
    if (!(u1.matrixLU().diagonal().cwiseAbs().minCoeff() > 0.0))
        throw NumericalError("care_no_stabilizing_solution",
                             fmt::format("flexloc::control::{}: U1 of the stable invariant subspace is singular", function));
    Mat x = u1.solve(Mat(U.bottomRows(n).transpose()));
    const Mat closed_loop_A = A - g * x;
    check_care_solution(x, closed_loop_A, function, margin_factor, abscissa, size);
    // A nearly singular U1 passes the checks above and gives a poor X: refused by its residual
    // (measured: 4e-15 .. 1.2e-11 on the thesis' hinf_exact filter AREs, at most 1.2e-10 in the
    // hinf tests; a nearly unreachable unstable mode gave 2.4e-4 and 0.55 with X symmetric,
    // test_care.cpp).
    const double residual = relative_care_residual(A, g, Mat(0.5 * (Q + Q.transpose())), x);
    if (!(residual <= balanced_hamiltonian_residual_limit))
        throw NumericalError("care_no_stabilizing_solution",
                             fmt::format("flexloc::control::{}: solution check 'residual' failed: relative residual {:.3g} "
                                         "> {:.0g} (U1 of the stable subspace nearly singular)",
                                         function, residual, balanced_hamiltonian_residual_limit));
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
    // 2e-18 on a 10-mode rate-sensor filter ARE (test_care.cpp), 9e-15 .. 3e-13 for the
    // Sec. 6.1 beam's filter ARE, 1.8e-8 and 1.2e-3 for X-AREs below their threshold.
    const long double residual = relative_care_residual(a_bar, g, q, x_ld);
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

}  // namespace flexloc::control
