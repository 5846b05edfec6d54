// RankUpdateEigen (core/rank_update_eigen.hpp): the eigen-decomposition of A + U V' for a
// block-diagonal A against Eigen's dense eigensolver, and the checks that make it refuse.
#include "core/rank_update_eigen.hpp"

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

using flexloc::Mat;
using flexloc::control::detail::CMat;
using flexloc::control::detail::Complex;
using flexloc::control::detail::CVec;
using flexloc::control::detail::RankUpdateEigen;

namespace {

// A modal plant's A: `modes` lightly damped 2x2 blocks [0 w; -w -2 zeta w] (w_k ~ k^2, the beam's
// spacing) and `weights` real 1x1 poles, with U, V' of rank m; `starts` its block starts.
struct Update {
    Mat A, U, Vt;
    std::vector<Eigen::Index> starts;
};
Update modal_update(int modes, int weights, int m, double gain, unsigned seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> g(0.0, 1.0);
    const int n = 2 * modes + weights;
    Update u;
    u.A = Mat::Zero(n, n);
    for (int k = 0; k < modes; ++k) {
        const double w = 3.5 * (k + 1) * (k + 1), zeta = 0.001 * (1.0 + 0.1 * k);
        u.A(2 * k, 2 * k + 1) = w;
        u.A(2 * k + 1, 2 * k) = -w;
        u.A(2 * k + 1, 2 * k + 1) = -2.0 * zeta * w;
        u.starts.push_back(2 * k);
    }
    for (int k = 0; k < weights; ++k) {
        u.A(2 * modes + k, 2 * modes + k) = -30.0 * (k + 1);
        u.starts.push_back(2 * modes + k);
    }
    u.starts.push_back(n);
    u.U.resize(n, m);
    u.Vt.resize(m, n);
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < m; ++j) {
            u.U(i, j) = gain * g(rng);
            u.Vt(j, i) = gain * g(rng);
        }
    return u;
}

// Largest distance from an eigenvalue of `a` to the nearest of `b`, relative to its size.
double spectrum_distance(const CVec& a, const CVec& b) {
    double worst = 0.0;
    for (Eigen::Index i = 0; i < a.size(); ++i)
        worst = std::max(worst, (b.array() - a[i]).abs().minCoeff() / std::abs(a[i]));
    return worst;
}

}  // namespace

TEST(RankUpdateEigen, MatchesTheDenseEigensolver) {
    for (const auto& [modes, weights, m, gain] :
         {std::tuple{10, 1, 2, 3.0}, std::tuple{10, 1, 2, 30.0}, std::tuple{25, 3, 3, 10.0}, std::tuple{4, 0, 1, 2.0}})
        for (const unsigned seed : {1u, 2u}) {
            const Update u = modal_update(modes, weights, m, gain, seed);
            RankUpdateEigen eig;
            SCOPED_TRACE(::testing::Message() << modes << " modes, m " << m << ", gain " << gain << ", seed " << seed);
            ASSERT_TRUE(eig.decompose(u.A, u.starts, u.U, u.Vt)) << eig.failure();
            const Mat F = u.A + u.U * u.Vt;
            const CVec reference = Eigen::EigenSolver<Mat>(F, false).eigenvalues();
            EXPECT_LT(spectrum_distance(eig.values(), reference), 1e-11);
            EXPECT_LT(spectrum_distance(reference, eig.values()), 1e-11);
            // W Lambda W^-1 = F, W^-1 from the left eigenvectors.
            const CMat product = eig.right() * eig.values().asDiagonal() * eig.left();
            EXPECT_LT((product - F.cast<Complex>()).norm(), 1e-11 * F.norm());
            EXPECT_LT((eig.left() * eig.right() - CMat::Identity(F.rows(), F.rows())).norm(), 1e-10);
        }
}

TEST(RankUpdateEigen, ModesTheUpdateDoesNotReachKeepTheirPoles) {
    // Rows of U zero on some modes (uncontrollable), columns of V' zero on others (unobservable),
    // both on a third: those eigenvalues stay on their poles, and their eigenvectors must still be
    // exact (the nearest-pole formula, no division by lambda - d).
    Update u = modal_update(8, 2, 2, 5.0, 3);
    u.U.middleRows(2, 2).setZero();
    u.Vt.middleCols(6, 2).setZero();
    u.U.middleRows(10, 2).setZero();
    u.Vt.middleCols(10, 2).setZero();
    u.U.row(17).setZero();
    RankUpdateEigen eig;
    ASSERT_TRUE(eig.decompose(u.A, u.starts, u.U, u.Vt)) << eig.failure();
    const Mat F = u.A + u.U * u.Vt;
    const CVec reference = Eigen::EigenSolver<Mat>(F, false).eigenvalues();
    EXPECT_LT(spectrum_distance(eig.values(), reference), 1e-12);
    const CMat product = eig.right() * eig.values().asDiagonal() * eig.left();
    EXPECT_LT((product - F.cast<Complex>()).norm(), 1e-11 * F.norm());
}

TEST(RankUpdateEigen, RefusesARepeatedEigenvalue) {
    // Two equal 1x1 poles the update does not reach: a double eigenvalue, so no eigenvector basis
    // that could be trusted (the caller falls back to a Schur form).
    Update u = modal_update(5, 2, 2, 2.0, 4);
    u.A(11, 11) = u.A(10, 10);
    u.U.bottomRows(2).setZero();
    RankUpdateEigen eig;
    EXPECT_FALSE(eig.decompose(u.A, u.starts, u.U, u.Vt));
    // The two eigenvectors built for the double eigenvalue come out (nearly) parallel, so the
    // condition check refuses it before the distinct-eigenvalue check is reached.
    EXPECT_STREQ(eig.failure(), "eigenvector_condition");
}

TEST(RankUpdateEigen, RefusesAnIllConditionedBasis) {
    // A 2x2 Jordan-like coupling: two poles 1e-9 apart joined by a large update entry give
    // eigenvectors at an angle ~1e-5, condition ~1e5 .. 1e9; with a near-defective pair it refuses.
    Update u = modal_update(3, 2, 1, 0.0, 5);
    u.A(6, 6) = -10.0;
    u.A(7, 7) = -10.0 - 1e-12;
    u.U.setZero();
    u.Vt.setZero();
    u.U(6, 0) = 1.0;
    u.Vt(0, 7) = 1e3;
    RankUpdateEigen eig;
    EXPECT_FALSE(eig.decompose(u.A, u.starts, u.U, u.Vt));
    EXPECT_STREQ(eig.failure(), "eigenvector_condition");
}
