// Riccati refinement in long double (control::refine_care, control::care_derivatives;
// core/care_refinement.cpp): accurate solutions kept, perturbations removed, derivatives against
// central differences of refined solutions.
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

using namespace flexloc::test_support;  // Mat, Vec, ClosedLoop, NumericalError, control

namespace {

// An H-infinity-type ARE A'X + XA - X (P P' - N N') X + M M' = 0 with a stabilizing solution
// from SB02OD (B = [P N], R = diag(I, -I)).
struct FactoredCare {
    Mat A, P, N, M;
    Mat solve() const {
        Mat B(A.rows(), P.cols() + N.cols());
        B << P, N;
        Mat R = Mat::Identity(B.cols(), B.cols());
        R.bottomRightCorner(N.cols(), N.cols()) *= -1.0;
        return control::care(A, B, M * M.transpose(), R, Mat());
    }
};

FactoredCare random_factored_care(std::mt19937& rng, int n) {
    return {random_stable(rng, n), random_matrix(rng, n, 2), 0.2 * random_matrix(rng, n, 1), random_matrix(rng, n, 3)};
}

}  // namespace

TEST(RefineCare, KeepsAnAccurateSolutionAndRemovesAPerturbation) {
    std::mt19937 rng(41);
    for (int trial = 0; trial < 5; ++trial) {
        const FactoredCare e = random_factored_care(rng, 6);
        const Mat X = e.solve();
        const control::CareRefinement kept = control::refine_care(e.A, e.P, e.N, e.M, X);
        EXPECT_TRUE(kept.start_stabilizing);
        EXPECT_LE(kept.residual, kept.initial_residual);
        EXPECT_LT(kept.residual, 1e-17);  // extended precision: below double roundoff
        EXPECT_LT((kept.X - X).norm(), 1e-13 * X.norm());
        // A start 1e-6 away converges back (Newton), to the same solution.
        const Mat start = X + 1e-6 * X.norm() * random_symmetric(rng, 6);
        const control::CareRefinement back = control::refine_care(e.A, e.P, e.N, e.M, start);
        EXPECT_GT(back.initial_residual, 1e-9);
        EXPECT_LT(back.residual, 1e-17);
        EXPECT_GE(back.steps, 2);
        EXPECT_LT((back.X - X).norm(), 1e-13 * X.norm()) << "trial " << trial;
    }
}

TEST(RefineCare, NonStabilizingStartIsReportedAndReturnedUnchanged) {
    // 2 a x - g x^2 + q = 0 with a = 1, g = 1, q = 3: x = 3 is stabilizing (a - g x = -2), x = -1
    // is not (a - g x = 2). Newton from -1 stays there; from 3.5 it finds 3.
    const Mat A = Mat::Constant(1, 1, 1.0), P = Mat::Constant(1, 1, 1.0), M = Mat::Constant(1, 1, std::sqrt(3.0));
    const control::CareRefinement wrong = control::refine_care(A, P, Mat(), M, Mat::Constant(1, 1, -1.0));
    EXPECT_FALSE(wrong.start_stabilizing);
    EXPECT_EQ(wrong.X(0, 0), -1.0);
    const control::CareRefinement right = control::refine_care(A, P, Mat(), M, Mat::Constant(1, 1, 3.5));
    EXPECT_TRUE(right.start_stabilizing);
    EXPECT_NEAR(right.X(0, 0), 3.0, 1e-15);
}

TEST(CareDerivatives, MatchCentralDifferencesOfRefinedSolutions) {
    std::mt19937 rng(43);
    const int n = 5;
    const FactoredCare e = random_factored_care(rng, n);
    const control::CareDirection dir{random_matrix(rng, n, n), random_matrix(rng, n, 2), 0.2 * random_matrix(rng, n, 1),
                                     random_matrix(rng, n, 3)};
    const Mat X = control::refine_care(e.A, e.P, e.N, e.M, e.solve()).X;
    const std::vector<Mat> d = control::care_derivatives(e.A, e.P, e.N, e.M, X, {dir, control::CareDirection{}});
    ASSERT_EQ(d.size(), 2u);
    EXPECT_EQ(d[1].norm(), 0.0);  // no change, no derivative
    const double h = 1e-5;
    auto at = [&](double t) {
        const FactoredCare shifted{e.A + t * dir.dA, e.P + t * dir.dP, e.N + t * dir.dN, e.M + t * dir.dM};
        return control::refine_care(shifted.A, shifted.P, shifted.N, shifted.M, shifted.solve()).X;
    };
    const Mat fd = (at(h) - at(-h)) / (2 * h);
    // Central differences: truncation O(h^2 X''') ~ 1e-10 relative here.
    EXPECT_LT((fd - d[0]).norm(), 1e-8 * d[0].norm());
}
