// Independent reference computations for the tests of the SDK control numerics (lyapunov, care,
// h2, control): dense Kronecker solves, closed forms, frequency sweeps, modal test systems.
#pragma once

#include "flexloc/control.hpp"
#include "flexloc/errors.hpp"
#include "flexloc/types.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include <cmath>
#include <complex>
#include <random>
#include <string>
#include <vector>

namespace flexloc::test_support {

// The names every control test uses, for `using namespace flexloc::test_support;`.
using flexloc::ClosedLoop;
using flexloc::Mat;
using flexloc::NumericalError;
using flexloc::Vec;
namespace control = flexloc::control;

// ---- independent reference computations ---------------------------------------------------

inline Mat random_matrix(std::mt19937& rng, Eigen::Index rows, Eigen::Index cols) {
    std::normal_distribution<double> normal(0.0, 1.0);
    Mat M(rows, cols);
    for (Eigen::Index j = 0; j < cols; ++j)
        for (Eigen::Index i = 0; i < rows; ++i) M(i, j) = normal(rng);
    return M;
}

inline Mat random_symmetric(std::mt19937& rng, Eigen::Index n) {
    const Mat M = random_matrix(rng, n, n);
    return M + M.transpose();
}

// A random non-normal stable matrix: shift a Gaussian matrix left of its spectral abscissa.
inline Mat random_stable(std::mt19937& rng, Eigen::Index n) {
    const Mat M = random_matrix(rng, n, n);
    const double abscissa = Eigen::EigenSolver<Mat>(M, false).eigenvalues().real().maxCoeff();
    return M - (abscissa + 0.5) * Mat::Identity(n, n);
}

// X with A X + X A' + Q = 0 from the dense Kronecker form (I (x) A + A (x) I) vec X = -vec Q.
inline Mat kronecker_lyapunov(const Mat& A, const Mat& Q) {
    const Eigen::Index n = A.rows();
    Mat K = Mat::Zero(n * n, n * n);
    for (Eigen::Index j = 0; j < n; ++j)
        for (Eigen::Index i = 0; i < n; ++i)
            for (Eigen::Index k = 0; k < n; ++k) {
                K(j * n + i, j * n + k) += A(i, k);  // (A X)_ij = sum_k A_ik X_kj
                K(j * n + i, k * n + i) += A(j, k);  // (X A')_ij = sum_k X_ik A_jk
            }
    const Vec x = K.fullPivLu().solve(-Eigen::Map<const Vec>(Q.data(), n * n));
    return Eigen::Map<const Mat>(x.data(), n, n);
}

inline double lyapunov_relative_residual(const Mat& A, const Mat& X, const Mat& Q) {
    return (A * X + X * A.transpose() + Q).norm() / (2.0 * A.norm() * X.norm() + Q.norm());
}

inline double care_relative_residual(const Mat& A, const Mat& B, const Mat& Q, const Mat& R, const Mat& L, const Mat& X) {
    const Mat XB_L = X * B + L;
    const Mat quadratic = XB_L * R.fullPivLu().solve(XB_L.transpose());
    const Mat residual = Q + A.transpose() * X + X * A - quadratic;
    return residual.norm() / (Q.norm() + 2.0 * A.norm() * X.norm() + quadratic.norm());
}

inline double max_real_eigenvalue(const Mat& A) { return Eigen::EigenSolver<Mat>(A, false).eigenvalues().real().maxCoeff(); }

// Largest singular value of C (jw I - A)^-1 B + D.
inline double gain_at(const Mat& A, const Mat& B, const Mat& C, const Mat& D, double w) {
    using Complex = std::complex<double>;
    using CMat = Eigen::MatrixXcd;
    const Eigen::Index n = A.rows();
    const CMat resolvent = CMat::Identity(n, n) * Complex(0.0, w) - A.cast<Complex>();
    CMat G = C.cast<Complex>() * resolvent.partialPivLu().solve(B.cast<Complex>());
    if (D.size() != 0) G += D.cast<Complex>();
    return Eigen::JacobiSVD<CMat>(G).singularValues()(0);
}

template <class F>
inline void expect_numerical_error(F&& f, const std::string& condition, const std::string& message_part = {}) {
    try {
        f();
        ADD_FAILURE() << "expected NumericalError(\"" << condition << "\"), nothing was thrown";
    } catch (const NumericalError& error) {
        EXPECT_EQ(error.condition(), condition) << error.what();
        if (!message_part.empty()) {
            EXPECT_NE(std::string(error.what()).find(message_part), std::string::npos) << error.what();
        }
    }
}

// A lightly damped modal system in first modal form (DESIGN.md Sec. 2): per mode
// A_i = [0 w; -w -2 zeta w], force input B_i = [0; b/w], rate output C_i = [0 c w].
struct ModalSystem {
    Mat A, B, C;
};
inline ModalSystem modal_system(const std::vector<double>& frequencies, double damping, const Mat& input_participation,
                         const Mat& output_participation) {
    const Eigen::Index modes = static_cast<Eigen::Index>(frequencies.size());
    ModalSystem s{Mat::Zero(2 * modes, 2 * modes), Mat::Zero(2 * modes, input_participation.cols()),
                  Mat::Zero(output_participation.rows(), 2 * modes)};
    for (Eigen::Index i = 0; i < modes; ++i) {
        const double w = frequencies[static_cast<std::size_t>(i)];
        s.A.block(2 * i, 2 * i, 2, 2) << 0.0, w, -w, -2.0 * damping * w;
        s.B.row(2 * i + 1) = input_participation.row(i) / w;
        s.C.col(2 * i + 1) = output_participation.col(i) * w;
    }
    return s;
}

/// An ill-conditioned test system for the Gramian refinement: A (n x n) non-normal, its entries
/// graded over `spread` orders of magnitude, with a pole at about -1e-6; B n x 1, C 2 x n.
struct GradedSystem {
    Mat A, B, C;
};
inline GradedSystem graded_nonnormal_system(double spread, int n = 8) {
    std::mt19937 rng(11);
    std::normal_distribution<double> normal;
    GradedSystem g;
    g.A = Mat::Zero(n, n);
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) g.A(i, j) = normal(rng) * std::pow(10.0, spread * (j - i) / n);
    for (int i = 0; i < n; ++i) g.A(i, i) = -std::pow(10.0, spread * i / n) - 1e-6;
    g.B = Mat::NullaryExpr(n, 1, [&] { return normal(rng); });
    g.C = Mat::NullaryExpr(2, n, [&] { return normal(rng); });
    return g;
}

}  // namespace flexloc::test_support
