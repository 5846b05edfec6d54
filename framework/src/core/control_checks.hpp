// Checks and small utilities shared by the SDK's control numerics (control.hpp), which are split
// by problem: lyapunov.cpp, care.cpp, h2.cpp, control.cpp (spectral abscissa, H-inf norm).
// Internal to libflexloc_core.
#pragma once

#include "core/slicot.hpp"
#include "flexloc/control.hpp"
#include "flexloc/errors.hpp"
#include "flexloc/types.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <string>

namespace flexloc::control::detail {

using slicot::fortran_int;
using slicot::fortran_logical;

inline constexpr double machine_epsilon = std::numeric_limits<double>::epsilon();
// Relative asymmetry ||X - X'||_F / ||X||_F above which a returned "symmetric" solution is
// rejected: far above the roundoff of a backward-stable solver, far below a wrong solution.
inline const double symmetry_tolerance = std::sqrt(machine_epsilon);

// "Stable" means max Re(lambda) < -stability_margin(A): eigenvalues within a small multiple of
// the QR algorithm's roundoff (eps ||A||) of the imaginary axis count as unstable, so a
// numerically marginal closed loop is never accepted as stable by the sign of roundoff.
inline double stability_margin(const Mat& A) { return 100.0 * machine_epsilon * A.norm(); }

inline fortran_int to_fortran(Eigen::Index value) {
    if (value > static_cast<Eigen::Index>(std::numeric_limits<fortran_int>::max()))
        throw Error(fmt::format("flexloc::control: dimension {} exceeds the Fortran INTEGER range", value));
    return static_cast<fortran_int>(value);
}

// Leading dimension of a Fortran array with `rows` rows (LAPACK wants at least 1).
inline fortran_int leading_dimension(Eigen::Index rows) { return to_fortran(std::max<Eigen::Index>(1, rows)); }

inline std::string shape(const Mat& M) { return fmt::format("{}x{}", M.rows(), M.cols()); }

inline void require_shape(const char* function, const char* name, const Mat& M, Eigen::Index rows, Eigen::Index cols) {
    if (M.rows() != rows || M.cols() != cols)
        throw Error(fmt::format("flexloc::control::{}: {} is {}, expected {}x{}", function, name, shape(M), rows, cols));
}

inline void require_square(const char* function, const char* name, const Mat& M) {
    if (M.rows() != M.cols())
        throw Error(fmt::format("flexloc::control::{}: {} is {}, must be square", function, name, shape(M)));
}

inline void require_finite(const char* function, const char* name, const Mat& M) {
    if (!M.allFinite())
        throw NumericalError("non_finite_input",
                             fmt::format("flexloc::control::{}: {} contains NaN or Inf", function, name));
}

inline double relative_asymmetry(const Mat& M) {
    const double size = M.norm();
    if (size == 0.0) return 0.0;
    return (M - M.transpose()).norm() / size;
}

// Inputs documented as symmetric: roundoff-level asymmetry is fine (we use the symmetric part),
// anything larger is a caller's bug, not a numerical condition.
inline void require_symmetric(const char* function, const char* name, const Mat& M) {
    const double asymmetry = relative_asymmetry(M);
    if (asymmetry > symmetry_tolerance)
        throw Error(fmt::format("flexloc::control::{}: {} must be symmetric (||{} - {}'||/||{}|| = {:.3g})", function,
                                name, name, name, name, asymmetry));
}

inline void symmetrize(Mat& M) {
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
inline double max_real_part(const double* real_parts, Eigen::Index count) {
    double largest = -std::numeric_limits<double>::infinity();
    for (Eigen::Index i = 0; i < count; ++i) largest = std::max(largest, real_parts[i]);
    return largest;
}

// min |lambda_i + lambda_j| over the eigenvalues wr + i wi: how close A X + X A' is to singular.
inline double min_eigenvalue_pair_sum(const Vec& wr, const Vec& wi) {
    double closest = std::numeric_limits<double>::infinity();
    for (Eigen::Index i = 0; i < wr.size(); ++i)
        for (Eigen::Index j = i; j < wr.size(); ++j)
            closest = std::min(closest, std::abs(std::complex<double>(wr[i] + wr[j], wi[i] + wi[j])));
    return closest;
}


// The three checks a returned CARE solution must pass (see control.hpp).
// `abscissa`/`size`, when given (finite), are the closed-loop spectral abscissa and the scale it
// was computed at (another route than eig(closed_loop_A)); otherwise eig(closed_loop_A) is used.
// ||A'X + XA - X G X + Q||_F / (||Q||_F + 2 ||A||_F ||X||_F + ||X G X||_F): the residual of a
// Riccati solution relative to the size of its terms (double or long double).
template <class Matrix>
auto relative_care_residual(const Matrix& A, const Matrix& G, const Matrix& Q, const Matrix& X) {
    using Scalar = typename Matrix::Scalar;
    const Matrix xgx = X * G * X;
    return (A.transpose() * X + X * A - xgx + Q).norm() / (Q.norm() + Scalar(2) * A.norm() * X.norm() + xgx.norm());
}

inline void check_care_solution(Mat& X, const Mat& closed_loop_A, const char* function, double margin_factor = 100.0,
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

}  // namespace flexloc::control::detail
