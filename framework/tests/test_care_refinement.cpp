// Riccati refinement in long double (control::refine_care, control::care_derivatives;
// core/care_refinement.cpp): accurate solutions kept, perturbations removed, the steps on double
// Schur forms against the long-double reference, derivatives against central differences of
// refined solutions and the same with the refinement's Schur form reused.
#include "core/care_refinement.hpp"
#include "flexloc/control.hpp"
#include "flexloc/errors.hpp"

#include "control_reference.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include <cmath>
#include <complex>
#include <functional>
#include <limits>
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
    control::detail::CareRefinementWork work;
    const control::CareRefinement wrong =
        control::detail::refine_care(A, P, Mat(), M, Mat::Constant(1, 1, -1.0), 16, {}, &work);
    EXPECT_FALSE(wrong.start_stabilizing);
    EXPECT_EQ(wrong.X(0, 0), -1.0);
    // The double-precision start already fails; the verdict is the long-double Schur form's.
    EXPECT_TRUE(work.repeated_in_long_double);
    EXPECT_EQ(work.double_factorizations, 1);
    EXPECT_EQ(work.long_double_factorizations, 1);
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

TEST(CareDerivatives, ExactlyZeroDirectionMatricesAreSkippedAndOneNonzeroEntryIsNot) {
    // A direction given as exactly-zero matrices (a design variable that moves P but not A, N, M)
    // gives the bits of the same direction with those matrices empty; a single nonzero entry in
    // dA is not skipped: it moves the derivative by its own (linear) contribution.
    std::mt19937 rng(47);
    const int n = 5;
    const FactoredCare e = random_factored_care(rng, n);
    const Mat X = control::refine_care(e.A, e.P, e.N, e.M, e.solve()).X;
    const Mat dP = random_matrix(rng, n, 2);
    const control::CareDirection zeros{Mat::Zero(n, n), dP, Mat::Zero(n, 1), Mat::Zero(n, 3)};
    const control::CareDirection empty{Mat(), dP, Mat(), Mat()};
    Mat single = Mat::Zero(n, n);
    single(2, 1) = 1e-3;
    const control::CareDirection one_entry{single, dP, Mat::Zero(n, 1), Mat::Zero(n, 3)};
    const control::CareDirection only_the_entry{single, Mat(), Mat(), Mat()};
    const std::vector<Mat> d = control::care_derivatives(e.A, e.P, e.N, e.M, X, {zeros, empty, one_entry, only_the_entry});
    ASSERT_EQ(d.size(), 4u);
    EXPECT_TRUE((d[0].array() == d[1].array()).all());
    EXPECT_GT(d[3].norm(), 0.0);
    EXPECT_LT((d[2] - d[0] - d[3]).norm(), 1e-12 * d[2].norm());
    // The skip tests values, not bits: -0.0 matrices are skipped like +0.0 ones (the same bits),
    // while a NaN entry is not zero and must reach the Lyapunov solve, which refuses its NaN
    // right-hand side (as without the skip).
    const control::CareDirection negative_zeros{Mat::Constant(n, n, -0.0), dP, Mat::Constant(n, 1, -0.0), Mat::Constant(n, 3, -0.0)};
    const std::vector<Mat> signed_zero = control::care_derivatives(e.A, e.P, e.N, e.M, X, {negative_zeros});
    EXPECT_TRUE((signed_zero[0].array() == d[0].array()).all());
    Mat nan_entry = Mat::Zero(n, 3);
    nan_entry(4, 0) = std::numeric_limits<double>::quiet_NaN();
    const control::CareDirection with_nan{Mat(), dP, Mat(), nan_entry};
    EXPECT_THROW(control::care_derivatives(e.A, e.P, e.N, e.M, X, {with_nan}), NumericalError);
    // An X with Inf (which the skipped zero dA would multiply) is refused, by name.
    Mat infinite = X;
    infinite(0, 0) = std::numeric_limits<double>::infinity();
    try {
        control::care_derivatives(e.A, e.P, e.N, e.M, infinite, {zeros});
        ADD_FAILURE() << "an X with Inf gave a derivative";
    } catch (const NumericalError& error) {
        EXPECT_NE(std::string(error.what()).find("X contains NaN or Inf"), std::string::npos) << error.what();
    }
}

TEST(RefineCare, DoubleStepsReachTheLongDoubleReference) {
    // From SB02OD's solution and from a start 1e-6 away: steps on double Schur forms (residuals
    // in long double) against every step on a long-double Schur form.
    std::mt19937 rng(47);
    control::detail::CareNewtonOptions reference_options;
    reference_options.double_steps = false;
    for (int trial = 0; trial < 5; ++trial) {
        const FactoredCare e = random_factored_care(rng, 6);
        const Mat X = e.solve();
        for (const Mat& start : {X, Mat(X + 1e-6 * X.norm() * random_symmetric(rng, 6))}) {
            control::detail::CareRefinementWork fast_work, reference_work;
            const control::CareRefinement fast = control::detail::refine_care(e.A, e.P, e.N, e.M, start, 16, {}, &fast_work);
            const control::CareRefinement reference =
                control::detail::refine_care(e.A, e.P, e.N, e.M, start, 16, reference_options, &reference_work);
            EXPECT_TRUE(fast.start_stabilizing);
            EXPECT_FALSE(fast_work.repeated_in_long_double);
            EXPECT_EQ(fast_work.long_double_factorizations, 0);  // the final judgment on a double form too
            EXPECT_GT(reference_work.long_double_factorizations, 1);
            EXPECT_EQ(reference_work.double_factorizations, 0);
            EXPECT_LT(fast.residual, 1e-17) << "trial " << trial;
            EXPECT_LT((fast.X - reference.X).norm(), 1e-14 * reference.X.norm()) << "trial " << trial;
        }
    }
}

TEST(RefineCare, SimplifiedStepsAreKeptOnlyWhileTheyContract) {
    // From a start 1e-6 away: after the first full step (residual cut by ~1e-6) the following
    // steps solve on its Schur form. With a contraction no step can meet, every simplified step
    // is taken again as a full one; both give the full steps' solution.
    std::mt19937 rng(53);
    const FactoredCare e = random_factored_care(rng, 6);
    const Mat X = e.solve();
    const Mat start = X + 1e-6 * X.norm() * random_symmetric(rng, 6);
    control::detail::CareNewtonOptions full, never;
    full.simplified = false;
    never.simplified_contraction = 0.0;
    control::detail::CareRefinementWork simplified_work, full_work, never_work;
    const control::CareRefinement simplified = control::detail::refine_care(e.A, e.P, e.N, e.M, start, 16, {}, &simplified_work);
    const control::CareRefinement all_full = control::detail::refine_care(e.A, e.P, e.N, e.M, start, 16, full, &full_work);
    const control::CareRefinement rejected = control::detail::refine_care(e.A, e.P, e.N, e.M, start, 16, never, &never_work);
    EXPECT_LT(simplified_work.double_factorizations, simplified.steps);  // some steps reused a form
    EXPECT_GE(full_work.double_factorizations, all_full.steps);          // one per step
    EXPECT_GE(never_work.double_factorizations, rejected.steps);
    for (const control::CareRefinement* r : {&simplified, &rejected}) {
        EXPECT_LT(r->residual, 1e-17);
        EXPECT_LT((r->X - all_full.X).norm(), 1e-14 * all_full.X.norm());
    }
}

TEST(CareDerivatives, ReuseTheRefinementsSchurFormBitForBit) {
    // care_derivatives right after refine_care solves on refine_care's final Schur form of
    // A - G X; with that form evicted (two other AREs refined since) it factors A - G X itself.
    // The same matrix factored by the same code: identical derivatives.
    std::mt19937 rng(59);
    const int n = 5;
    const FactoredCare e = random_factored_care(rng, n), other1 = random_factored_care(rng, n), other2 = random_factored_care(rng, n);
    const control::CareDirection dir{random_matrix(rng, n, n), random_matrix(rng, n, 2), 0.2 * random_matrix(rng, n, 1),
                                     random_matrix(rng, n, 3)};
    const Mat X = control::refine_care(e.A, e.P, e.N, e.M, e.solve()).X;
    ASSERT_TRUE(control::detail::has_refined_factorization(e.A, e.P, e.N, e.M, X));
    const std::vector<Mat> reused = control::care_derivatives(e.A, e.P, e.N, e.M, X, {dir});
    control::refine_care(other1.A, other1.P, other1.N, other1.M, other1.solve());
    EXPECT_TRUE(control::detail::has_refined_factorization(e.A, e.P, e.N, e.M, X));  // the last two are kept
    control::refine_care(other2.A, other2.P, other2.N, other2.M, other2.solve());
    ASSERT_FALSE(control::detail::has_refined_factorization(e.A, e.P, e.N, e.M, X));
    const std::vector<Mat> factored = control::care_derivatives(e.A, e.P, e.N, e.M, X, {dir});
    ASSERT_EQ(reused.size(), 1u);
    ASSERT_EQ(factored.size(), 1u);
    EXPECT_GT(reused[0].norm(), 0.0);
    EXPECT_TRUE((reused[0].array() == factored[0].array()).all());
    // Another X (one ulp in one entry) or another equation is not taken for the refined one.
    const Mat Y = control::refine_care(e.A, e.P, e.N, e.M, e.solve()).X;
    Mat shifted = Y;
    shifted(0, 0) = std::nextafter(Y(0, 0), 2.0 * Y(0, 0));
    EXPECT_FALSE(control::detail::has_refined_factorization(e.A, e.P, e.N, e.M, shifted));
    EXPECT_FALSE(control::detail::has_refined_factorization(e.A, e.P, e.N, 2.0 * e.M, Y));
}

TEST(CareDerivatives, RefinedDoubleSolvesMatchTheLongDoubleForm) {
    // care_derivatives on refine_care's final double Schur form (solves refined against
    // long-double residuals, the default) against the same on its long-double Schur form
    // (long_double_judgment): the same X, derivatives equal to the long-double solve's accuracy.
    std::mt19937 rng(59);
    control::detail::CareNewtonOptions long_double_form;
    long_double_form.long_double_judgment = true;
    for (int trial = 0, drawn = 0; trial < 5; ++drawn) {
        ASSERT_LT(drawn, 50);
        const FactoredCare e = random_factored_care(rng, 6);
        Mat X0;
        try {
            X0 = e.solve();
        } catch (const NumericalError&) {
            continue;  // a random plant without a stabilizing solution: draw another
        }
        ++trial;
        const control::CareDirection dir{random_matrix(rng, 6, 6), random_matrix(rng, 6, 2), 0.2 * random_matrix(rng, 6, 1),
                                         random_matrix(rng, 6, 3)};
        control::detail::CareRefinementWork fast_work, reference_work;
        const Mat X = control::detail::refine_care(e.A, e.P, e.N, e.M, X0, 16, {}, &fast_work).X;
        EXPECT_EQ(fast_work.long_double_factorizations, 0);
        const std::vector<Mat> fast = control::care_derivatives(e.A, e.P, e.N, e.M, X, {dir});
        const Mat X_reference = control::detail::refine_care(e.A, e.P, e.N, e.M, X0, 16, long_double_form, &reference_work).X;
        EXPECT_EQ(reference_work.long_double_factorizations, 1);
        ASSERT_TRUE((X_reference.array() == X.array()).all()) << "trial " << trial;  // the same steps; only the judgment differs
        ASSERT_TRUE(control::detail::has_refined_factorization(e.A, e.P, e.N, e.M, X));
        const std::vector<Mat> reference = control::care_derivatives(e.A, e.P, e.N, e.M, X, {dir});
        EXPECT_LT((fast[0] - reference[0]).norm(), 1e-14 * reference[0].norm()) << "trial " << trial;
    }
}

TEST(CareDerivatives, SolveFallsBackToTheLongDoubleFormWhereDoubleHasNone) {
    // S = diag(1, -(1 - 2^-60)): lambda_1 + lambda_2 = 2^-60 in long double, 0 once S is rounded
    // to double, so the double solve is not finite; the long-double form solves it. A stable S
    // needs no fallback and gives the long-double solution.
    using LongMat = flexloc::control::detail::LongMat;
    LongMat S = LongMat::Zero(2, 2);
    S(0, 0) = 1.0L;
    S(1, 1) = -(1.0L - std::ldexp(1.0L, -60));
    const LongMat C = LongMat::Ones(2, 2);
    LongMat E;
    bool long_double = false;
    ASSERT_TRUE(control::detail::solve_newton_operator(S, C, E, long_double));
    EXPECT_TRUE(long_double);
    EXPECT_NEAR(static_cast<double>(E(0, 1) / std::ldexp(1.0L, 60)), 1.0, 1e-12);  // e12 = c12 / 2^-60
    const LongMat residual = S * E + E * S.transpose() - C;
    EXPECT_LT(static_cast<double>(residual.norm()), 1e-12);

    std::mt19937 rng(61);
    const LongMat stable = random_stable(rng, 6).cast<long double>();
    const LongMat C6 = LongMat(random_symmetric(rng, 6).cast<long double>());
    ASSERT_TRUE(control::detail::solve_newton_operator(stable, C6, E, long_double));
    EXPECT_FALSE(long_double);
    const LongMat r6 = stable * E + E * stable.transpose() - C6;
    EXPECT_LT(static_cast<double>(r6.norm() / C6.norm()), 1e-17);
}
