// Riccati equations (flexloc/control.hpp, core/care.cpp): closed forms, residuals, stabilizing
// solutions, named failures, the rate-sensor filter ARE at sensor noise 1e-5.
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

TEST(Care, ScalarClosedForm) {
    // 2 a x - g x^2 + q = 0, stabilizing root x = (a + sqrt(a^2 + g q)) / g.
    const double a = 1.0, g = 2.0, q = 3.0;
    const double expected = (a + std::sqrt(a * a + g * q)) / g;
    EXPECT_NEAR(control::care(Mat::Constant(1, 1, a), Mat::Constant(1, 1, g), Mat::Constant(1, 1, q))(0, 0), expected,
                1e-13);
    EXPECT_NEAR(control::care(Mat::Constant(1, 1, a), Mat::Constant(1, 1, std::sqrt(g)), Mat::Constant(1, 1, q),
                              Mat::Identity(1, 1), Mat())(0, 0),
                expected, 1e-13);
}

TEST(Care, DoubleIntegratorClosedForm) {
    // A = [0 1; 0 0], B = [0; 1], Q = I, R = 1: X = [sqrt 3, 1; 1, sqrt 3].
    Mat A(2, 2), B(2, 1), expected(2, 2);
    A << 0, 1, 0, 0;
    B << 0, 1;
    expected << std::sqrt(3.0), 1.0, 1.0, std::sqrt(3.0);
    const Mat schur = control::care(A, B * B.transpose(), Mat::Identity(2, 2));
    const Mat pencil = control::care(A, B, Mat::Identity(2, 2), Mat::Identity(1, 1), Mat());
    EXPECT_LT((schur - expected).norm(), 1e-13);
    EXPECT_LT((pencil - expected).norm(), 1e-13);
}

TEST(Care, RandomProblemResidualSymmetryStabilityAndBothMethodsAgree) {
    std::mt19937 rng(777);
    const Eigen::Index n = 8, m = 3;
    const Mat A = random_matrix(rng, n, n);  // typically unstable: the CARE must stabilize it
    const Mat B = random_matrix(rng, n, m);
    const Mat Cq = random_matrix(rng, n, n);
    const Mat Q = Cq.transpose() * Cq;
    const Mat Rf = random_matrix(rng, m, m);
    const Mat R = Rf * Rf.transpose() + Mat::Identity(m, m);
    const Mat G = B * R.inverse() * B.transpose();

    const Mat X = control::care(A, 0.5 * (G + G.transpose()), Q);
    EXPECT_LT(care_relative_residual(A, B, Q, R, Mat::Zero(n, m), X), 1e-13);
    EXPECT_EQ((X - X.transpose()).norm(), 0.0);
    EXPECT_LT(max_real_eigenvalue(A - G * X), 0.0);
    EXPECT_GT(Eigen::SelfAdjointEigenSolver<Mat>(X).eigenvalues().minCoeff(), 0.0);  // Q > 0: X > 0

    const Mat X_pencil = control::care(A, B, Q, R, Mat());
    EXPECT_LT((X_pencil - X).norm() / X.norm(), 1e-11);
    EXPECT_EQ((X_pencil - X_pencil.transpose()).norm(), 0.0);
}

// A lightly damped modal plant with collocated inputs: the ARE's solution is nearly diagonal, the
// situation of the coprime designs' diagonal starts (4.71)-(4.72).
struct LightlyDampedAre {
    Mat A, B, Q;
};
LightlyDampedAre lightly_damped_are(std::mt19937& rng, int modes, double zeta, double input_scale) {
    const Eigen::Index n = 2 * modes;
    LightlyDampedAre p;
    p.A = Mat::Zero(n, n);
    for (int i = 0; i < modes; ++i) {
        const double w = 1.0 + 1.3 * i;
        p.A.block(2 * i, 2 * i, 2, 2) << -zeta * w, w, -w, -zeta * w;
    }
    p.B = input_scale * random_matrix(rng, n, 2);
    const Mat C = random_matrix(rng, 2, n);
    p.Q = C.transpose() * C;
    return p;
}

TEST(CareSimplifiedNewton, ConvergesFromANearbyStartToTheSchurSolution) {
    std::mt19937 rng(31);
    const LightlyDampedAre p = lightly_damped_are(rng, 8, 0.01, 0.3);
    const Mat G = p.B * p.B.transpose();
    const Mat reference = control::care(p.A, G, p.Q);
    // A start 2 % off, as the diagonal AREs are on lightly damped plants.
    Mat X = reference + 0.02 * reference.norm() / std::sqrt(static_cast<double>(p.A.rows())) *
                            random_symmetric(rng, p.A.rows()) / 4.0;
    ASSERT_LT(max_real_eigenvalue(p.A - G * X), 0.0);
    ASSERT_TRUE(control::care_simplified_newton(p.A, p.B, p.Q, X));
    EXPECT_EQ((X - X.transpose()).norm(), 0.0);
    EXPECT_LT((X - reference).norm() / reference.norm(), 1e-12);
    const Mat residual = p.A.transpose() * X + X * p.A - X * G * X + p.Q;
    EXPECT_LT(residual.norm() / p.Q.norm(), 1e-13);
    EXPECT_LT(max_real_eigenvalue(p.A - G * X), 0.0);
}

TEST(CareSimplifiedNewton, ConvergesWithRealPolesAndOneInput) {
    // The chord steps' solver meets 1x1 and 2x2 Schur blocks (two real states appended, as the
    // coprime plants' weight states are) and a single input (m = 1 in the rank-2m updates).
    std::mt19937 rng(34);
    LightlyDampedAre p = lightly_damped_are(rng, 7, 0.01, 0.3);
    const Eigen::Index modal = p.A.rows(), n = modal + 2;
    Mat A = Mat::Zero(n, n);
    A.topLeftCorner(modal, modal) = p.A;
    A(modal, modal) = -0.7;
    A(modal + 1, modal + 1) = -4.0;
    const Mat B = 0.3 * random_matrix(rng, n, 1), C = random_matrix(rng, 2, n);
    const Mat G = B * B.transpose(), Q = C.transpose() * C;
    const Mat reference = control::care(A, G, Q);
    Mat X = reference + 0.02 * reference.norm() / std::sqrt(static_cast<double>(n)) * random_symmetric(rng, n) / 4.0;
    ASSERT_LT(max_real_eigenvalue(A - G * X), 0.0);
    ASSERT_TRUE(control::care_simplified_newton(A, B, Q, X));
    EXPECT_EQ((X - X.transpose()).norm(), 0.0);
    EXPECT_LT((X - reference).norm() / reference.norm(), 1e-12);
    const Mat residual = A.transpose() * X + X * A - X * G * X + Q;
    EXPECT_LT(residual.norm() / Q.norm(), 1e-13);
}

TEST(CareSimplifiedNewton, RefusesAStartWhoseStepsDoNotContract) {
    // From X0 = 0 with strong inputs the chord operator A is far from A - G X: a step does not
    // halve the previous one, and the caller must take full Newton steps.
    std::mt19937 rng(32);
    const LightlyDampedAre p = lightly_damped_are(rng, 6, 0.01, 3.0);
    Mat X = Mat::Zero(p.A.rows(), p.A.rows());
    EXPECT_FALSE(control::care_simplified_newton(p.A, p.B, p.Q, X));
}

TEST(CareSimplifiedNewton, RefusesANonStabilizingStart) {
    std::mt19937 rng(33);
    LightlyDampedAre p = lightly_damped_are(rng, 4, 0.01, 0.3);
    p.A += 0.5 * Mat::Identity(p.A.rows(), p.A.rows());  // unstable, and X0 = 0 does not stabilize it
    Mat X = Mat::Zero(p.A.rows(), p.A.rows());
    EXPECT_FALSE(control::care_simplified_newton(p.A, p.B, p.Q, X));
}

TEST(Care, CrossTermMatchesTheEquivalentProblemWithoutIt) {
    // (A, B, Q, R, L) has the same X as (A - B R^-1 L', G = B R^-1 B', Q - L R^-1 L').
    std::mt19937 rng(4242);
    const Eigen::Index n = 6, m = 2;
    const Mat A = random_matrix(rng, n, n);
    const Mat B = random_matrix(rng, n, m);
    const Mat Cz = random_matrix(rng, n + m, n), Dz = random_matrix(rng, n + m, m);
    const Mat Q = Cz.transpose() * Cz, R = Dz.transpose() * Dz, L = Cz.transpose() * Dz;
    const Mat R_inverse = R.inverse();
    const Mat G = B * R_inverse * B.transpose();
    const Mat Q_reduced = Q - L * R_inverse * L.transpose();
    const Mat X_reference = control::care(A - B * R_inverse * L.transpose(), 0.5 * (G + G.transpose()),
                                          0.5 * (Q_reduced + Q_reduced.transpose()));
    const Mat X = control::care(A, B, Q, R, L);
    EXPECT_LT((X - X_reference).norm() / X_reference.norm(), 1e-10);
    EXPECT_LT(care_relative_residual(A, B, Q, R, L, X), 1e-13);
}

TEST(Care, TinyRScalarClosedForm) {
    // x = q / (sqrt(a^2 + b^2 q / r) - a): the same root written without cancellation.
    const double a = -1.0, b = 1.0, q = 1.0, r = 1e-10;
    const double expected = q / (std::sqrt(a * a + b * b * q / r) - a);
    const Mat X = control::care(Mat::Constant(1, 1, a), Mat::Constant(1, 1, b), Mat::Constant(1, 1, q),
                                Mat::Constant(1, 1, r), Mat());
    EXPECT_NEAR(X(0, 0) / expected, 1.0, 1e-9);  // SB02MD on this problem is exact to 1e-16
}

TEST(Care, TinyAndBadlyScaledRHaveSmallResiduals) {
    std::mt19937 rng(99);
    const Eigen::Index n = 10, m = 2;
    const Mat A = random_stable(rng, n);
    const Mat B = random_matrix(rng, n, m);
    const Mat Q = Mat::Identity(n, n);
    Mat R_badly_scaled = Mat::Zero(m, m);
    R_badly_scaled.diagonal() << 1e-8, 1e6;
    for (const Mat& R : {Mat(1e-10 * Mat::Identity(m, m)), R_badly_scaled}) {
        const Mat X = control::care(A, B, Q, R, Mat());
        EXPECT_LT(care_relative_residual(A, B, Q, R, Mat::Zero(n, m), X), 1e-10) << "R = " << R.diagonal().transpose();
        const Mat closed_loop = A - B * R.inverse() * B.transpose() * X;
        EXPECT_LT(max_real_eigenvalue(closed_loop), 0.0);
    }
}

TEST(Care, UnstabilizablePairHasNoStabilizingSolution) {
    // The unstable mode +1 is not reachable from u; Q > 0 makes it matter.
    Mat A = Mat::Zero(2, 2), B(2, 1);
    A.diagonal() << 1.0, -1.0;
    B << 0.0, 1.0;
    expect_numerical_error([&] { control::care(A, B * B.transpose(), Mat::Identity(2, 2)); },
                           "care_no_stabilizing_solution");
    expect_numerical_error([&] { control::care(A, B, Mat::Identity(2, 2), Mat::Identity(1, 1), Mat()); },
                           "care_no_stabilizing_solution");
}

TEST(Care, UndampedModeWithoutStateWeightHasNoStabilizingSolution) {
    // Q = 0 and A with eigenvalues +-j: the Hamiltonian has eigenvalues on the imaginary axis.
    Mat A(2, 2), B(2, 1);
    A << 0.0, 1.0, -1.0, 0.0;
    B << 0.0, 1.0;
    expect_numerical_error([&] { control::care(A, B * B.transpose(), Mat::Zero(2, 2)); },
                           "care_no_stabilizing_solution");
    expect_numerical_error([&] { control::care(A, B, Mat::Zero(2, 2), Mat::Identity(1, 1), Mat()); },
                           "care_no_stabilizing_solution");
}

TEST(Care, SingularRIsRefused) {
    expect_numerical_error(
        [&] { control::care(-Mat::Identity(2, 2), Mat::Identity(2, 2), Mat::Identity(2, 2), Mat::Zero(2, 2), Mat()); },
        "care_singular_r");
}

// ---- spectral abscissa, H-infinity norm ----------------------------------------------------

// The H-infinity filter ARE's data of a 10-mode beam (zeta = 0.001) with two rate sensors at noise
// eps = 1e-5 and one disturbance.
struct RateSensorFilter {
    static constexpr int modes = 10, n = 2 * modes;
    static constexpr double eps = 1e-5;
    Mat A = Mat::Zero(n, n), B1 = Mat::Zero(n, 1), C2 = Mat::Zero(2, n), C1 = Mat::Zero(2, n);
    RateSensorFilter() {
        const double pi = 3.14159265358979323846;
        for (int k = 1; k <= modes; ++k) {
            const double w = k * k * pi * pi;
            const int i = 2 * (k - 1);
            A(i, i + 1) = 1.0;
            A(i + 1, i) = -w * w;
            A(i + 1, i + 1) = -2e-3 * w;
            const auto phi = [&](double x) { return std::sqrt(2.0) * std::sin(k * pi * x); };
            B1(i + 1, 0) = 10.0 * phi(0.35);
            C2(0, i + 1) = phi(0.33);
            C2(1, i + 1) = phi(0.6);
            C1(0, i) = phi(0.33);
            C1(1, i) = phi(0.6);
        }
    }
};

TEST(Care, RateSensorFilterAreWithTinyNoiseIsSolvedAtEveryGamma) {
    // The H-infinity filter ARE of a 10-mode beam (zeta = 0.001) with two rate sensors at noise
    // 1e-5: A Y + Y A' - Y (C2'C2 / eps^2 - C1'C1 / g^2) Y + B1 B1' = 0 in care's form. The rate
    // sensors' zero at s = 0 gives the Hamiltonian a real pair near 0 (+-4.2e-5, long double),
    // which QZ on the plain pencil turns into a complex pair on the wrong side: measured, SB02OD
    // alone failed (INFO = 4 / 5) at 7 of these 9 gammas, the symplectic retry at the same 7; the
    // long-double Hamiltonian retry solves them (relative residual 5e-19 .. 2e-18 there).
    const RateSensorFilter f;
    const Mat &A = f.A, &B1 = f.B1, &C2 = f.C2, &C1 = f.C1;
    const int n = static_cast<int>(A.rows());
    const double eps = RateSensorFilter::eps;
    Mat By(n, 4);
    By << C2.transpose(), C1.transpose();
    using LMat = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;
    for (double g : {0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 64.0, 256.0, 1024.0}) {
        Mat Ry = Mat::Zero(4, 4);
        Ry.diagonal() << eps * eps, eps * eps, -g * g, -g * g;
        Mat Y;
        ASSERT_NO_THROW(Y = control::care(A.transpose(), By, B1 * B1.transpose(), Ry, Mat(), 1.0)) << "gamma " << g;
        // Residual in long double (in double, X B R^-1 B' X with R = 1e-10 loses it).
        const LMat y = Y.cast<long double>(), a = A.cast<long double>(), b = By.cast<long double>();
        const LMat quadratic = y * b * Ry.diagonal().cwiseInverse().cast<long double>().asDiagonal() * b.transpose() * y;
        const LMat residual = a * y + y * a.transpose() - quadratic + (B1 * B1.transpose()).cast<long double>();
        EXPECT_LT(static_cast<double>(residual.norm() / (quadratic.norm() + 2.0L * a.norm() * y.norm())), 1e-7) << "gamma " << g;
        // Y >= 0: the retries' Y have smallest eigenvalue +5.8e-15 (||Y|| = 1.1e-4); SB02OD's own
        // first-attempt Y at gamma 4 and 64 have -1.2e-8 and residual 3e-8 (open, see
        // hinf_exact/README.md), hence the loose bound.
        EXPECT_GT(Eigen::SelfAdjointEigenSolver<Mat>(Y).eigenvalues()[0], -2e-4 * Y.norm()) << "gamma " << g;
    }
}

TEST(Care, BalancedHamiltonianSolvesTheRateSensorFilterAre) {
    // The filter ARE above with G = C2'C2 / eps^2 - C1'C1 / g^2 formed (||G|| ~ 1e11):
    // care_balanced_hamiltonian's solution against Newton in extended precision from it (on the
    // Sec. 6.1 beam SB02MD fails on this kind of ARE; test_hinf.cpp).
    const RateSensorFilter f;
    const Mat At = f.A.transpose(), Q = f.B1 * f.B1.transpose();
    for (double g : {0.5, 1.0, 4.0, 64.0, 1024.0}) {
        const Mat G = f.C2.transpose() * f.C2 / (RateSensorFilter::eps * RateSensorFilter::eps) -
                      f.C1.transpose() * f.C1 / (g * g);
        Mat Y;
        ASSERT_NO_THROW(Y = control::care_balanced_hamiltonian(At, G, Q, 1.0)) << "gamma " << g;
        const control::CareRefinement reference =
            control::refine_care(At, f.C2.transpose() / RateSensorFilter::eps, f.C1.transpose() / g, f.B1, Y);
        ASSERT_TRUE(reference.start_stabilizing) << "gamma " << g;
        // Measured: residual 4e-16 .. 6e-16 relative, Newton's correction 3e-11 .. 8e-11 of ||Y||.
        EXPECT_LT(reference.initial_residual, 1e-14) << "gamma " << g;
        EXPECT_LT((Y - reference.X).norm(), 1e-9 * reference.X.norm()) << "gamma " << g;
    }
    // No stabilizing solution: an undamped mode that neither G nor Q reaches (imaginary-axis
    // eigenvalues of the Hamiltonian): named, not returned.
    Mat A = Mat::Zero(2, 2);
    A << 0.0, 1.0, -4.0, 0.0;
    try {
        control::care_balanced_hamiltonian(A, Mat::Zero(2, 2), Mat::Zero(2, 2));
        ADD_FAILURE() << "no stabilizing solution exists";
    } catch (const NumericalError& e) {
        EXPECT_EQ(e.condition(), "care_no_stabilizing_solution");
    }
}

TEST(Care, BalancedHamiltonianRefusesAnInaccurateSolution) {
    // An unstable mode that G barely reaches (G ~ delta^2 there), in coordinates rotated by 30
    // degrees so that the diagonal balancing cannot rescale it: X ~ 2 / delta^2 along that
    // direction comes from a U1 entry ~ delta^2 / 2 that the Schur vectors carry with an absolute
    // error ~ eps. Such an X is symmetric and stabilizing enough to pass those checks: its residual
    // (measured 1.3e-10, 2.4e-4, 0.55 relative for the three deltas) refuses it.
    const double c = std::cos(0.5236), s = std::sin(0.5236);
    Mat R(2, 2);
    R << c, -s, s, c;
    for (double delta : {1e-3, 1e-6, 1e-9}) {
        const Mat A = R * Vec((Vec(2) << 1.0, -1.0).finished()).asDiagonal() * R.transpose();
        const Mat G = R * Vec((Vec(2) << delta * delta, 1.0).finished()).asDiagonal() * R.transpose();
        const Mat Q = Mat::Identity(2, 2);
        if (delta > 1e-4) {
            const Mat X = control::care_balanced_hamiltonian(A, G, Q);
            const Mat XGX = X * G * X;
            const double residual = (A.transpose() * X + X * A - XGX + Q).norm() /
                                    (Q.norm() + 2.0 * A.norm() * X.norm() + XGX.norm());
            EXPECT_LE(residual, 1e-8) << "delta " << delta << ": a returned X satisfies its equation";
            continue;
        }
        try {
            control::care_balanced_hamiltonian(A, G, Q);
            ADD_FAILURE() << "delta " << delta << ": an X with a large residual was returned";
        } catch (const NumericalError& e) {
            EXPECT_EQ(e.condition(), "care_no_stabilizing_solution");
            EXPECT_NE(std::string(e.what()).find("solution check 'residual' failed"), std::string::npos) << e.what();
        }
    }
}

}  // namespace
