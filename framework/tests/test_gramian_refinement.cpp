// The predicted stop of the Gramian refinement (core/gramian_refinement.hpp): it returns the same
// Gramian, to the last bit, as the loop that forms every residual, on a well-conditioned modal loop
// (where it saves the second residual) and on ill-conditioned non-normal ones (where the full loop
// needs three or four residuals).
#include "core/gramian_refinement.hpp"
#include "core/sparse_double_double.hpp"

#include "flexloc/control.hpp"

#include "control_reference.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <utility>

namespace {

using flexloc::Mat;
using flexloc::Vec;
using namespace flexloc::control;
using namespace flexloc::control::detail;

// What h2_squared hands to refine_gramian: A balanced, its Schur form, Q = B B' in double-double
// and the double-precision Bartels-Stewart solution of A L + L A' + Q = 0 (or, transposed, of
// A' L + L A + C'C = 0).
struct Loop {
    Mat A;
    Vec balance;
    SchurFactor factor;
    DoubleDoubleMat Qc, Qo;
    Mat first_c, first_o;
};

Loop prepare(const Mat& A, const Mat& B, const Mat& C) {
    Loop loop;
    loop.A = A;
    loop.balance = balance_diagonally(loop.A);
    const Mat Bb = loop.balance.cwiseInverse().asDiagonal() * B, Cb = C * loop.balance.asDiagonal();
    loop.factor.factor(loop.A, "test");
    double_double_product(Bb, {Bb.transpose(), {}}, loop.Qc);
    double_double_product(Cb.transpose(), {Cb, {}}, loop.Qo);
    const Mat& U = loop.factor.vectors;
    Mat row;
    Mat Y = -(U.transpose() * Bb * Bb.transpose() * U);
    loop.factor.solve_lyapunov(Y, false, row);
    loop.first_c = U * Y * U.transpose();
    Y = -(U.transpose() * Cb.transpose() * Cb * U);
    loop.factor.solve_lyapunov(Y, true, row);
    loop.first_o = U * Y * U.transpose();
    return loop;
}

struct Both {
    RefinedGramian observability, controllability;
};

// Both Gramians as h2_squared refines them: observability first, whose first rate bounds the
// controllability Gramian's; `sparse` false forces the dense residual product.
Both refine_both(const Loop& loop, bool predict, bool sparse = true) {
    Mat row;
    RefinementPrediction prediction;
    prediction.stop = predict;
    prediction.sparse_product = sparse;
    Both both;
    both.observability = refine_gramian(loop.A.transpose(), loop.Qo, loop.factor, true, loop.first_o,
                                        loop.balance.cwiseInverse(), row, prediction);
    prediction.first_rate = both.observability.first_rate;
    both.controllability =
        refine_gramian(loop.A, loop.Qc, loop.factor, false, loop.first_c, loop.balance, row, prediction);
    return both;
}

void expect_same_bits(const RefinedGramian& predicted, const RefinedGramian& full) {
    EXPECT_TRUE(predicted.L.hi == full.L.hi);
    EXPECT_TRUE(predicted.L.lo == full.L.lo);
    EXPECT_LE(predicted.residuals, full.residuals);
    EXPECT_EQ(predicted.corrections, full.corrections);
}

// Lightly damped modes (zeta = 0.02, w = 1 .. 15^2) with a collocated rank-2 feedback: the loops
// of the coprime and low-authority designs.
Loop modal_loop() {
    const int modes = 15, n = 2 * modes;
    std::mt19937 rng(5);
    std::normal_distribution<double> normal;
    Mat A = Mat::Zero(n, n), G(n, 2);
    for (int i = 0; i < modes; ++i) {
        const double w = (i + 1.0) * (i + 1.0);
        A.block(2 * i, 2 * i, 2, 2) << 0.0, w, -w, -0.04 * w;
    }
    for (Eigen::Index k = 0; k < G.size(); ++k) G(k) = normal(rng);
    A -= 0.1 * G * G.transpose();
    const Mat B = Mat::NullaryExpr(n, 1, [&] { return normal(rng); });
    const Mat C = Mat::NullaryExpr(3, n, [&] { return normal(rng); });
    return prepare(A, B, C);
}

// One correction brings L to double precision, and the next is predicted far below it: the
// second residual is skipped, the Gramians are the same.
TEST(GramianRefinement, PredictedStopSkipsTheSecondResidualOnAWellConditionedLoop) {
    const Loop loop = modal_loop();
    const Both predicted = refine_both(loop, true), full = refine_both(loop, false);
    for (const auto* pair : {&predicted.observability, &predicted.controllability}) {
        EXPECT_TRUE(pair->predicted_stop);
        EXPECT_EQ(pair->residuals, 1);
        EXPECT_EQ(pair->corrections, 1);
        EXPECT_GT(pair->first_rate, 0.0);
    }
    EXPECT_EQ(full.observability.residuals, 2);
    EXPECT_EQ(full.controllability.residuals, 2);
    expect_same_bits(predicted.observability, full.observability);
    expect_same_bits(predicted.controllability, full.controllability);
}

// Non-normal A with entries over 8 .. 14 orders of magnitude and a pole at -1e-6 (the case of
// test_double_double.cpp where the plain solve loses up to 2e-7 of J): the full loop takes up to
// four residuals; the prediction stops it only where the next correction would have been below
// double precision, so the Gramians are the same bits, and it does save residuals after later
// steps (measured contraction) on some of these loops.
TEST(GramianRefinement, PredictedStopReturnsTheFullLoopsGramianOnIllConditionedLoops) {
    int full_residuals = 0, predicted_residuals = 0, longest_full = 0, later_stops = 0;
    for (double spread : {8.0, 10.0, 12.0, 14.0}) {
        const auto [A, B, C] = flexloc::test_support::graded_nonnormal_system(spread);
        const Loop loop = prepare(A, B, C);
        const Both predicted = refine_both(loop, true), full = refine_both(loop, false);
        SCOPED_TRACE(spread);
        expect_same_bits(predicted.observability, full.observability);
        expect_same_bits(predicted.controllability, full.controllability);
        for (const auto* r : {&full.observability, &full.controllability}) {
            full_residuals += r->residuals;
            longest_full = std::max(longest_full, r->residuals);
        }
        for (const auto* r : {&predicted.observability, &predicted.controllability}) {
            predicted_residuals += r->residuals;
            if (r->predicted_stop && r->residuals >= 2) ++later_stops;  // on a measured rate
        }
    }
    EXPECT_GE(longest_full, 3);  // the cases are ill-conditioned (else they prove nothing)
    EXPECT_LT(predicted_residuals, full_residuals);
    EXPECT_GE(later_stops, 1);
}

// A large first rate from the other Gramian (an ill-conditioned operator) keeps the loop from
// stopping on its first prediction: it forms the second residual as the full loop does.
TEST(GramianRefinement, FirstRateFloorKeepsTheSecondResidual) {
    const Loop loop = modal_loop();
    Mat row;
    RefinementPrediction prediction;
    const RefinedGramian free = refine_gramian(loop.A, loop.Qc, loop.factor, false, loop.first_c, loop.balance, row,
                                               prediction);
    prediction.first_rate = 1e-3;
    const RefinedGramian bounded = refine_gramian(loop.A, loop.Qc, loop.factor, false, loop.first_c, loop.balance, row,
                                                  prediction);
    ASSERT_EQ(free.corrections, 1);
    EXPECT_EQ(free.residuals, 1);
    EXPECT_FALSE(bounded.predicted_stop);
    EXPECT_EQ(bounded.residuals, 2);
    EXPECT_TRUE(bounded.L.hi == free.L.hi);
}

}  // namespace

namespace {

// A loop shaped like coprime_hiramoto's: a modal plant (2 x 2 blocks [0 w; -w -2 zeta w]) and a
// modal controller of the same size, coupled by the thin products B2 C_K and B_K C2 of two
// actuators and sensors, so most entries are exact zeros (79 % on the Sec. 6.1 beam).
Loop thin_coupled_modal_loop() {
    const int modes = 10, half = 2 * modes, n = 2 * half;
    std::mt19937 rng(11);
    std::normal_distribution<double> normal;
    Mat A = Mat::Zero(n, n);
    for (int part = 0; part < 2; ++part)
        for (int i = 0; i < modes; ++i) {
            const double w = (i + 1.0) * (i + 1.0) * (part == 0 ? 1.0 : 1.3);
            A.block(part * half + 2 * i, part * half + 2 * i, 2, 2) << 0.0, w, -w, -0.04 * w;
        }
    // Actuators and sensors act on the velocity rows and columns only (as a modal plant's B2, C2).
    Mat B2 = Mat::Zero(half, 2), C2 = Mat::Zero(2, half), BK = Mat::Zero(half, 2), CK = Mat::Zero(2, half);
    for (int i = 0; i < modes; ++i)
        for (int j = 0; j < 2; ++j) {
            B2(2 * i + 1, j) = normal(rng);
            C2(j, 2 * i + 1) = normal(rng);
            BK(2 * i + 1, j) = 0.3 * normal(rng);
            CK(j, 2 * i + 1) = 0.3 * normal(rng);
        }
    A.topRightCorner(half, half) = -B2 * CK;
    A.bottomLeftCorner(half, half) = BK * C2;
    const Mat B = Mat::NullaryExpr(n, 1, [&] { return normal(rng); });
    const Mat C = Mat::NullaryExpr(3, n, [&] { return normal(rng); });
    return prepare(A, B, C);
}

// The residual by the closed loop's nonzeros gives the Gramians of the dense product: the same
// bits with the predicted stop (one residual, of the double-precision L), and with the full loop,
// whose second residual multiplies L.lo by DGEMM, the same hi part and lo parts equal to their
// last bits (the one rounding of adding that product, see sparse_double_double.hpp).
// The product needs a symmetric L: prepare()'s first solutions U Y U' are not exactly symmetric
// (h2_squared symmetrizes its own), and with them the dense product runs and the bits agree too.
TEST(GramianRefinement, SparseResidualGivesTheDenseProductsGramians) {
    const Loop unsymmetric = thin_coupled_modal_loop();
    ASSERT_FALSE(unsymmetric.first_c == unsymmetric.first_c.transpose());
    Loop symmetric = unsymmetric;
    symmetric.first_c = 0.5 * (unsymmetric.first_c + unsymmetric.first_c.transpose());
    symmetric.first_o = 0.5 * (unsymmetric.first_o + unsymmetric.first_o.transpose());
    SparseRows pattern;
    sparse_rows(symmetric.A, pattern);
    ASSERT_LE(pattern.density(), sparse_product_density);  // the sparse product does run
    const Loop* symmetric_loop = &symmetric;
    for (const auto& [loop, predict] : {std::pair{symmetric_loop, true}, std::pair{symmetric_loop, false},
                                        std::pair{&unsymmetric, true}, std::pair{&unsymmetric, false}}) {
        SCOPED_TRACE(testing::Message() << (loop == symmetric_loop ? "symmetric" : "unsymmetric") << " L, predict "
                                        << predict);
        const Both sparse = refine_both(*loop, predict, true), dense = refine_both(*loop, predict, false);
        for (const auto& [s, d] : {std::pair{&sparse.observability, &dense.observability},
                                   std::pair{&sparse.controllability, &dense.controllability}}) {
            EXPECT_EQ(s->residuals, d->residuals);
            EXPECT_EQ(s->corrections, d->corrections);
            EXPECT_GE(s->corrections, 1);
            EXPECT_TRUE(s->L.hi == d->L.hi);
            if (predict) {
                EXPECT_TRUE(s->L.lo == d->L.lo);
            } else {
                EXPECT_LE((s->L.lo - d->L.lo).cwiseAbs().maxCoeff(), 0x1p-104 * d->L.hi.cwiseAbs().maxCoeff());
            }
        }
        if (!predict) {
            EXPECT_GE(dense.controllability.residuals, 2);  // the lo path ran
        }
    }
}

}  // namespace
