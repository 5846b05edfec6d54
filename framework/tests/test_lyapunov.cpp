// Lyapunov equations (flexloc/control.hpp, core/lyapunov.cpp) against dense Kronecker solves and
// closed forms.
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

// ---- Lyapunov ------------------------------------------------------------------------------

TEST(Lyapunov, MatchesKroneckerSolveOnRandomStableMatrices) {
    std::mt19937 rng(12345);
    for (const Eigen::Index n : {1, 2, 5, 30}) {
        const Mat A = random_stable(rng, n);
        const Mat Q = random_symmetric(rng, n);
        const Mat X = control::lyapunov(A, Q);
        const Mat reference = kronecker_lyapunov(A, Q);
        EXPECT_LT((X - reference).norm() / reference.norm(), 1e-10) << "n = " << n;
        EXPECT_LT(lyapunov_relative_residual(A, X, Q), 1e-14) << "n = " << n;
        EXPECT_EQ((X - X.transpose()).norm(), 0.0) << "n = " << n;
    }
}

TEST(Lyapunov, ScalarClosedForm) {
    // 2 a x + q = 0.
    const Mat X = control::lyapunov(Mat::Constant(1, 1, -2.0), Mat::Constant(1, 1, 3.0));
    EXPECT_NEAR(X(0, 0), 0.75, 1e-15);
}

TEST(Lyapunov, ModalBlockGramianIsTheThesisDiagonal) {
    // Lemma 4.2.2 / (4.61): for one first-modal-form block the controllability Gramian is
    // ||B_i||^2 / (4 zeta w) I.
    const double w = 7.0, zeta = 0.002, b = 1.3;
    Mat A(2, 2), B(2, 1);
    A << 0.0, w, -w, -2.0 * zeta * w;
    B << 0.0, b / w;
    const Mat X = control::lyapunov(A, B * B.transpose());
    const double expected = B.squaredNorm() / (4.0 * zeta * w);
    EXPECT_NEAR(X(0, 0) / expected, 1.0, 1e-12);
    EXPECT_NEAR(X(1, 1) / expected, 1.0, 1e-12);
    EXPECT_NEAR(X(0, 1) / expected, 0.0, 1e-12);
}

TEST(Lyapunov, SolvesUnstableButNonsingularEquations) {
    Mat A = Mat::Zero(2, 2);
    A.diagonal() << 1.0, 2.0;
    const Mat X = control::lyapunov(A, Mat::Identity(2, 2));
    EXPECT_NEAR(X(0, 0), -0.5, 1e-15);
    EXPECT_NEAR(X(1, 1), -0.25, 1e-15);
}

TEST(Lyapunov, SingularEquationIsANamedError) {
    Mat A = Mat::Zero(2, 2);
    A.diagonal() << 1.0, -1.0;  // lambda_1 + lambda_2 = 0
    expect_numerical_error([&] { control::lyapunov(A, Mat::Identity(2, 2)); }, "lyapunov_singular");
    expect_numerical_error([&] { control::lyapunov(Mat::Zero(1, 1), Mat::Identity(1, 1)); }, "lyapunov_singular");
}

TEST(Lyapunov, RejectsBadInputs) {
    EXPECT_THROW(control::lyapunov(Mat::Identity(2, 3), Mat::Identity(2, 2)), flexloc::Error);
    EXPECT_THROW(control::lyapunov(-Mat::Identity(2, 2), Mat::Identity(3, 3)), flexloc::Error);
    Mat nonsymmetric = Mat::Identity(2, 2);
    nonsymmetric(0, 1) = 1.0;
    EXPECT_THROW(control::lyapunov(-Mat::Identity(2, 2), nonsymmetric), flexloc::Error);
    Mat with_nan = -Mat::Identity(2, 2);
    with_nan(1, 0) = std::nan("");
    expect_numerical_error([&] { control::lyapunov(with_nan, Mat::Identity(2, 2)); }, "non_finite_input");
    EXPECT_EQ(control::lyapunov(Mat(0, 0), Mat(0, 0)).size(), 0);
}

TEST(LyapunovSolver, ReusedFactorizationMatchesKroneckerSolves) {
    std::mt19937 rng(606);
    for (const Eigen::Index n : {1, 2, 5, 30}) {
        const Mat A = random_stable(rng, n);
        const control::LyapunovSolver solver(A);
        EXPECT_NEAR(solver.spectral_abscissa(), max_real_eigenvalue(A), 1e-12) << "n = " << n;
        for (int repeat = 0; repeat < 3; ++repeat) {  // several right-hand sides on one factorization
            const Mat Q = random_symmetric(rng, n);
            const Mat X = solver.solve(Q);
            const Mat reference = kronecker_lyapunov(A, Q);
            EXPECT_LT((X - reference).norm() / reference.norm(), 1e-10) << "n = " << n;
            EXPECT_LT(lyapunov_relative_residual(A, X, Q), 1e-14) << "n = " << n;
            const Mat Xt = solver.solve_transposed(Q);
            const Mat reference_t = kronecker_lyapunov(A.transpose(), Q);
            EXPECT_LT((Xt - reference_t).norm() / reference_t.norm(), 1e-10) << "n = " << n;
            EXPECT_LT(lyapunov_relative_residual(A.transpose(), Xt, Q), 1e-14) << "n = " << n;
        }
    }
}

TEST(LyapunovSolver, DiagonalBalancingSolvesTheUnbalancedEquations) {
    // States scaled 1e-2 .. 1e2 apart: DGEBAL finds a non-trivial D, and the solutions must be those
    // of A itself (X = D Z D, resp. D^-1 Z D^-1, from the balanced form's Z).
    std::mt19937 rng(4242);
    const Eigen::Index n = 12;
    Vec scaling(n);
    for (Eigen::Index i = 0; i < n; ++i) scaling[i] = std::pow(10.0, -2.0 + 4.0 * static_cast<double>(i) / (n - 1));
    const Mat A = scaling.asDiagonal() * random_stable(rng, n) * scaling.cwiseInverse().asDiagonal();
    const control::LyapunovSolver balanced(A, control::Balancing::diagonal), plain(A);
    EXPECT_EQ(balanced.balancing(), control::Balancing::diagonal);
    EXPECT_EQ(plain.balancing(), control::Balancing::none);
    EXPECT_EQ(balanced.matrix(), A);  // the unbalanced A, entry by entry
    EXPECT_NEAR(balanced.spectral_abscissa(), max_real_eigenvalue(A), 1e-10 * A.norm());
    const Mat Q = random_symmetric(rng, n);
    const Mat X = balanced.solve(Q), Xt = balanced.solve_transposed(Q);
    const Mat reference = kronecker_lyapunov(A, Q), reference_t = kronecker_lyapunov(A.transpose(), Q);
    EXPECT_LT((X - reference).norm() / reference.norm(), 1e-9);
    EXPECT_LT((Xt - reference_t).norm() / reference_t.norm(), 1e-9);
    EXPECT_LT(lyapunov_relative_residual(A, X, Q), 1e-13);
    EXPECT_LT(lyapunov_relative_residual(A.transpose(), Xt, Q), 1e-13);
    EXPECT_EQ((X - X.transpose()).norm(), 0.0);
    // Without balancing the same equations, to the same standard: the two agree.
    EXPECT_LT((plain.solve(Q) - X).norm() / X.norm(), 1e-9);
}

TEST(LyapunovSolver, LapackSchurFormAboveItsThresholdMatchesSb03md) {
    // From 75 states SchurFactor takes LAPACK DGEES instead of Eigen's RealSchur: both sides of
    // the switch and a larger size against SB03MD (control::lyapunov, its own Schur form), for
    // the solver and for h2_squared (which also refines on the factorization).
    std::mt19937 rng(7575);
    for (const Eigen::Index n : {74, 75, 120}) {
        const Mat A = random_stable(rng, n);
        const control::LyapunovSolver solver(A);
        EXPECT_NEAR(solver.spectral_abscissa(), max_real_eigenvalue(A), 1e-10) << "n = " << n;
        const Mat Q = random_symmetric(rng, n);
        const Mat X = solver.solve(Q), Xt = solver.solve_transposed(Q);
        const Mat reference = control::lyapunov(A, Q), reference_t = control::lyapunov(A.transpose(), Q);
        EXPECT_LT((X - reference).norm() / reference.norm(), 1e-10) << "n = " << n;
        EXPECT_LT((Xt - reference_t).norm() / reference_t.norm(), 1e-10) << "n = " << n;
        EXPECT_LT(lyapunov_relative_residual(A, X, Q), 1e-14) << "n = " << n;
        EXPECT_LT(lyapunov_relative_residual(A.transpose(), Xt, Q), 1e-14) << "n = " << n;
        const Mat B = random_matrix(rng, n, 2), C = random_matrix(rng, 3, n);
        const auto h2 = control::h2_squared(A, B, C, {}, {}, {});
        const Mat Lc = control::lyapunov(A, B * B.transpose());
        EXPECT_LT((h2.Lc - Lc).norm() / Lc.norm(), 1e-10) << "n = " << n;
        EXPECT_NEAR(h2.J / (C * Lc * C.transpose()).trace(), 1.0, 1e-10) << "n = " << n;
    }
}

TEST(LyapunovSolver, SingularEquationIsANamedError) {
    Mat A = Mat::Zero(2, 2);
    A.diagonal() << 1.0, -1.0;
    const control::LyapunovSolver solver(A);
    expect_numerical_error([&] { solver.solve(Mat::Identity(2, 2)); }, "lyapunov_singular");
    EXPECT_THROW(solver.solve(Mat::Identity(3, 3)), flexloc::Error);
}

// ---- CARE ----------------------------------------------------------------------------------

}  // namespace
