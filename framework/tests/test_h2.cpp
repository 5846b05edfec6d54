// H2 norm squared and its gradient (flexloc/control.hpp, core/h2.cpp) against trace formulas,
// Kronecker solves, SB03MD and central differences.
#include "flexloc/control.hpp"
#include "flexloc/errors.hpp"

#include "control_reference.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include <cmath>
#include <complex>
#include <functional>
#include <random>
#include <string>
#include <vector>

namespace {

using namespace flexloc::test_support;  // Mat, Vec, ClosedLoop, NumericalError, control

TEST(H2Squared, FirstOrderAnalyticValue) {
    // ||c b / (s - a)||_2^2 = c^2 b^2 / (-2 a).
    const auto result = control::h2_squared(Mat::Constant(1, 1, -2.0), Mat::Constant(1, 1, 3.0),
                                            Mat::Constant(1, 1, 0.5), {}, {}, {});
    EXPECT_NEAR(result.J, 0.25 * 9.0 / 4.0, 1e-15);
    EXPECT_EQ(result.gradient.size(), 0);
}

TEST(H2Squared, MatchesDirectTraceFormulaAndBothGramians) {
    std::mt19937 rng(2024);
    const Eigen::Index n = 9, m = 2, p = 3;
    const Mat A = random_stable(rng, n), B = random_matrix(rng, n, m), C = random_matrix(rng, p, n);
    const auto result = control::h2_squared(A, B, C, {}, {}, {});
    const Mat Lc = kronecker_lyapunov(A, B * B.transpose());
    const Mat Lo = kronecker_lyapunov(A.transpose(), C.transpose() * C);
    const double J = (C * Lc * C.transpose()).trace();
    EXPECT_NEAR(result.J / J, 1.0, 1e-11);
    EXPECT_NEAR((B.transpose() * Lo * B).trace() / J, 1.0, 1e-11);  // the dual formula
    EXPECT_NEAR(result.spectral_abscissa, max_real_eigenvalue(A), 1e-12);
    EXPECT_LT((result.Lc - Lc).norm() / Lc.norm(), 1e-11);
    EXPECT_LT((result.Lo - Lo).norm() / Lo.norm(), 1e-11);
}

TEST(H2Squared, GramiansMatchKroneckerSolvesAcrossSizes) {
    // h2_squared has its own Bartels-Stewart solver on one shared Schur form: check it on sizes
    // with real and complex eigenvalues, and on a symmetric A (real eigenvalues only).
    std::mt19937 rng(8080);
    for (const Eigen::Index n : {1, 2, 3, 7, 30}) {
        const Eigen::Index m = 2, p = 3;
        for (const bool symmetric : {false, true}) {
            Mat A = random_stable(rng, n);
            if (symmetric) {
                const Mat M = random_matrix(rng, n, n);
                A = -(M * M.transpose() + 0.1 * Mat::Identity(n, n));
            }
            const Mat B = random_matrix(rng, n, m), C = random_matrix(rng, p, n);
            const auto result = control::h2_squared(A, B, C, {}, {}, {});
            const Mat Lc = kronecker_lyapunov(A, B * B.transpose());
            const Mat Lo = kronecker_lyapunov(A.transpose(), C.transpose() * C);
            EXPECT_LT((result.Lc - Lc).norm() / Lc.norm(), 1e-10) << "n = " << n << " symmetric " << symmetric;
            EXPECT_LT((result.Lo - Lo).norm() / Lo.norm(), 1e-10) << "n = " << n << " symmetric " << symmetric;
            EXPECT_LT(lyapunov_relative_residual(A, result.Lc, B * B.transpose()), 1e-14) << "n = " << n;
            EXPECT_LT(lyapunov_relative_residual(A.transpose(), result.Lo, C.transpose() * C), 1e-14) << "n = " << n;
            EXPECT_NEAR(result.J / (C * Lc * C.transpose()).trace(), 1.0, 1e-10) << "n = " << n;
        }
    }
}

TEST(H2Squared, LightlyDampedDenseSystemAgreesWithSb03md) {
    // 21 modes (42 states), zeta = 0.001, made dense by an orthogonal similarity: compare the
    // shared-Schur Gramians with two independent SB03MD solves (control::lyapunov).
    std::vector<double> frequencies;
    Mat input(21, 2), output(3, 21);
    std::mt19937 rng(5);
    for (int i = 0; i < 21; ++i) frequencies.push_back(std::pow(i + 1.0, 2.0));
    input = random_matrix(rng, 21, 2);
    output = random_matrix(rng, 3, 21);
    const ModalSystem s = modal_system(frequencies, 0.001, input, output);
    const Mat Q_orthogonal = Eigen::HouseholderQR<Mat>(random_matrix(rng, 42, 42)).householderQ();
    const Mat A = Q_orthogonal.transpose() * s.A * Q_orthogonal, B = Q_orthogonal.transpose() * s.B,
              C = s.C * Q_orthogonal;
    const auto result = control::h2_squared(A, B, C, {}, {}, {});
    const Mat Lc = control::lyapunov(A, B * B.transpose());
    const Mat Lo = control::lyapunov(A.transpose(), C.transpose() * C);
    EXPECT_LT((result.Lc - Lc).norm() / Lc.norm(), 1e-9);
    EXPECT_LT((result.Lo - Lo).norm() / Lo.norm(), 1e-9);
    EXPECT_LT(lyapunov_relative_residual(A, result.Lc, B * B.transpose()), 1e-14);
}

TEST(H2Squared, GradientMatchesCentralDifferences) {
    std::mt19937 rng(31415);
    const Eigen::Index n = 10, m = 2, p = 3;
    const int design_variables = 3;
    const Mat A = random_stable(rng, n), B = random_matrix(rng, n, m), C = random_matrix(rng, p, n);
    std::vector<Mat> dA, dB, dC;
    for (int k = 0; k < design_variables; ++k) {
        dA.push_back(random_matrix(rng, n, n));
        dB.push_back(random_matrix(rng, n, m));
        dC.push_back(random_matrix(rng, p, n));
    }
    dB[1] = Mat();  // an empty entry is a zero derivative
    const auto result = control::h2_squared(A, B, C, dA, dB, dC);
    ASSERT_EQ(result.gradient.size(), design_variables);

    const double h = 1e-5;
    for (int k = 0; k < design_variables; ++k) {
        const auto J_at = [&](double t) {
            const Mat Bt = dB[k].size() ? Mat(B + t * dB[k]) : B;
            return control::h2_squared(A + t * dA[k], Bt, C + t * dC[k], {}, {}, {}).J;
        };
        const double central = (J_at(h) - J_at(-h)) / (2.0 * h);
        EXPECT_LT(std::abs(result.gradient[k] - central) / std::abs(central), 1e-6) << "design variable " << k;
    }

    // Only dA given: the other lists empty mean zero derivatives.
    const auto only_A = control::h2_squared(A, B, C, dA, {}, {});
    const double central_A = (control::h2_squared(A + h * dA[0], B, C, {}, {}, {}).J -
                              control::h2_squared(A - h * dA[0], B, C, {}, {}, {}).J) /
                             (2.0 * h);
    EXPECT_LT(std::abs(only_A.gradient[0] - central_A) / std::abs(central_A), 1e-6);
}

TEST(H2Squared, LightlyDampedModalGradient) {
    // 6 modes, zeta = 0.001, one collocated pair: the thesis' regime of very narrow peaks.
    std::vector<double> frequencies;
    Mat input(6, 1);
    for (int i = 0; i < 6; ++i) {
        frequencies.push_back(std::pow(i + 1.0, 2.0) * 9.87);
        input(i, 0) = std::sin((i + 1) * 0.7);
    }
    const ModalSystem s = modal_system(frequencies, 0.001, input, input.transpose());
    // A design direction that moves the pair: d(input)/dx = cos((i + 1) 0.7) * (i + 1) 0.7.
    Mat d_input(6, 1);
    for (int i = 0; i < 6; ++i) d_input(i, 0) = std::cos((i + 1) * 0.7) * (i + 1) * 0.7;
    const ModalSystem ds = modal_system(frequencies, 0.001, d_input, d_input.transpose());
    const auto result = control::h2_squared(s.A, s.B, s.C, {}, {ds.B}, {ds.C});
    const double h = 1e-6;
    const double central = (control::h2_squared(s.A, s.B + h * ds.B, s.C + h * ds.C, {}, {}, {}).J -
                            control::h2_squared(s.A, s.B - h * ds.B, s.C - h * ds.C, {}, {}, {}).J) /
                           (2.0 * h);
    EXPECT_LT(std::abs(result.gradient[0] - central) / std::abs(central), 1e-6);
}

TEST(H2Squared, FeedthroughIsRefused) {
    ClosedLoop loop{-Mat::Identity(2, 2), Mat::Ones(2, 1), Mat::Ones(1, 2), Mat::Constant(1, 1, 1e-3)};
    expect_numerical_error([&] { control::h2_squared(loop, {}, {}, {}); }, "h2_feedthrough");
    loop.D.setZero();
    EXPECT_NEAR(control::h2_squared(loop, {}, {}, {}).J, 2.0, 1e-14);  // G = 2 / (s + 1): ||G||_2^2 = 4 / 2
}

TEST(H2Squared, UnstableClosedLoopIsRefusedWithItsAbscissa) {
    Mat A = -Mat::Identity(3, 3);
    A(2, 2) = 0.25;
    expect_numerical_error([&] { control::h2_squared(A, Mat::Ones(3, 1), Mat::Ones(1, 3), {}, {}, {}); },
                           "closed_loop_unstable", "0.25");
    // An eigenvalue at 0 makes the Lyapunov equation singular too: instability is named first.
    A(2, 2) = 0.0;
    expect_numerical_error([&] { control::h2_squared(A, Mat::Ones(3, 1), Mat::Ones(1, 3), {}, {}, {}); },
                           "closed_loop_unstable");
}

TEST(H2Squared, MismatchedDerivativeListsAreABug) {
    const Mat A = -Mat::Identity(2, 2), B = Mat::Ones(2, 1), C = Mat::Ones(1, 2);
    EXPECT_THROW(control::h2_squared(A, B, C, {A, A}, {B}, {}), flexloc::Error);
    EXPECT_THROW(control::h2_squared(A, B, C, {Mat::Ones(3, 3)}, {}, {}), flexloc::Error);
}

// ---- xerbla_ override ----------------------------------------------------------------------

}  // namespace
