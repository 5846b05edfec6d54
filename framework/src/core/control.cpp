// Exact control numerics of the SDK (flexloc/control.hpp) on top of SLICOT 5.0: the spectral
// abscissa and the H-infinity norm here; Lyapunov (lyapunov.cpp), Riccati (care.cpp) and H2
// (h2.cpp) beside it, sharing core/control_checks.hpp.
//
// Every routine validates shapes and finiteness first (a shape error is a programming error:
// flexloc::Error; a failed numerical condition: flexloc::NumericalError with a condition name),
// copies its inputs into Fortran-ordered work arrays (Eigen is column-major already), calls
// SLICOT, turns INFO into a named condition, and checks what SLICOT returned.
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

}  // namespace flexloc::control
