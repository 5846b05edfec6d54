// h2_squared_block_triangular against the general h2_squared on the same block-triangular system.
#include "core/h2_block_triangular.hpp"
#include "flexloc/control.hpp"
#include "flexloc/errors.hpp"

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <random>
#include <utility>

using namespace flexloc;

namespace {
Mat stable_block(int n, std::mt19937& rng) {
    std::normal_distribution<double> g(0.0, 1.0);
    Mat M(n, n);
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) M(i, j) = g(rng);
    // Shift the spectrum left of the imaginary axis with a lightly damped margin.
    const double shift = Eigen::EigenSolver<Mat>(M).eigenvalues().real().maxCoeff() + 0.05;
    return M - shift * Mat::Identity(n, n);
}

/// A random stable block upper triangular system [A11 A12; 0 A22], B, C and `k` random
/// derivative directions dA, dB, dC.
struct TriangularCase {
    Mat A11, A12, A22, A, B, C;
    std::vector<Mat> dA, dB, dC;
};
TriangularCase triangular_case(int n1, int n2, int m, int p, int k, unsigned seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> g(0.0, 1.0);
    const int n = n1 + n2;
    TriangularCase c;
    c.A11 = stable_block(n1, rng);
    c.A22 = stable_block(n2, rng);
    c.A12.resize(n1, n2);
    c.B.resize(n, m);
    c.C.resize(p, n);
    for (auto* M : {&c.A12, &c.B, &c.C})
        for (int i = 0; i < M->rows(); ++i)
            for (int j = 0; j < M->cols(); ++j) (*M)(i, j) = g(rng);
    c.A = Mat::Zero(n, n);
    c.A.topLeftCorner(n1, n1) = c.A11;
    c.A.topRightCorner(n1, n2) = c.A12;
    c.A.bottomRightCorner(n2, n2) = c.A22;
    for (int i = 0; i < k; ++i) {
        c.dA.push_back(Mat::Random(n, n));
        c.dB.push_back(Mat::Random(n, m));
        c.dC.push_back(Mat::Random(p, n));
    }
    return c;
}
}  // namespace

TEST(H2BlockTriangular, MatchesTheGeneralSolver) {
    const auto [A11, A12, A22, A, B, C, dA, dB, dC] = triangular_case(7, 5, 3, 4, 2, 7);
    const control::H2Result full = control::h2_squared(A, B, C, dA, dB, dC);
    const control::H2Result blocks = control::h2_squared_block_triangular(A11, A12, A22, B, C, dA, dB, dC);
    EXPECT_NEAR(blocks.J, full.J, 1e-10 * full.J);
    EXPECT_LT((blocks.gradient - full.gradient).norm(), 1e-9 * full.gradient.norm());
    EXPECT_LT((blocks.Lc - full.Lc).norm(), 1e-10 * full.Lc.norm());
    EXPECT_LT((blocks.Lo - full.Lo).norm(), 1e-10 * full.Lo.norm());
    EXPECT_NEAR(blocks.spectral_abscissa, full.spectral_abscissa, 1e-10);
}

TEST(H2BlockTriangular, TakesTheCallersFactorOfExactlyItsFirstBlock) {
    // solve_low_rank with a LyapunovSolver factor of A11 (diagonal balancing): the same J and
    // sensitivities bit for bit as factoring A11 itself; a factor of any other matrix (here A11
    // rounded differently in one entry) or an unbalanced one is ignored.
    auto c = triangular_case(9, 9, 2, 3, 0, 11);
    const int r = 2;
    const Mat F = c.A12.leftCols(r), Gc = Mat::Random(r, 9);
    c.A11.row(0) *= 1e3;  // badly scaled, so DGEBAL's D is not the identity
    control::detail::BlockTriangularH2 fresh, shared;
    const double J = fresh.solve_low_rank(c.A11, F, Gc, c.A22, c.B, c.C);
    EXPECT_FALSE(fresh.reused_A11_factor());
    const auto factor = std::make_shared<const control::LyapunovSolver>(c.A11, control::Balancing::diagonal);
    EXPECT_EQ(shared.solve_low_rank(c.A11, F, Gc, c.A22, c.B, c.C, factor.get()), J);
    EXPECT_TRUE(shared.reused_A11_factor());
    const Mat W = Mat::Random(18, 3), V = Mat::Random(18, 2);
    Mat JW_fresh, JV_fresh, JW_shared, JV_shared;
    fresh.sensitivity_products(W, V, JW_fresh, JV_fresh);
    shared.sensitivity_products(W, V, JW_shared, JV_shared);
    EXPECT_EQ(JW_shared, JW_fresh);
    EXPECT_EQ(JV_shared, JV_fresh);
    Mat other = c.A11;
    other(3, 4) = std::nextafter(other(3, 4), 1e300);
    const control::LyapunovSolver other_factor(other, control::Balancing::diagonal);
    EXPECT_EQ(shared.solve_low_rank(c.A11, F, Gc, c.A22, c.B, c.C, &other_factor), J);
    EXPECT_FALSE(shared.reused_A11_factor());
    const control::LyapunovSolver unbalanced(c.A11);
    EXPECT_EQ(shared.solve_low_rank(c.A11, F, Gc, c.A22, c.B, c.C, &unbalanced), J);
    EXPECT_FALSE(shared.reused_A11_factor());
    // A factor of another size is ignored too (compared before the entries, which Eigen's ==
    // would read out of bounds in a Release build).
    const control::LyapunovSolver smaller(c.A11.topLeftCorner(8, 8), control::Balancing::diagonal);
    EXPECT_EQ(shared.solve_low_rank(c.A11, F, Gc, c.A22, c.B, c.C, &smaller), J);
    EXPECT_FALSE(shared.reused_A11_factor());
}

TEST(H2BlockTriangular, RefusesAnUnstableBlock) {
    const Mat A11 = Mat::Identity(2, 2) * -1.0, A22 = Mat::Identity(2, 2) * 0.5, A12 = Mat::Ones(2, 2);
    try {
        control::h2_squared_block_triangular(A11, A12, A22, Mat::Ones(4, 1), Mat::Ones(1, 4), {}, {}, {});
        FAIL() << "expected closed_loop_unstable";
    } catch (const NumericalError& e) {
        EXPECT_EQ(e.condition(), "closed_loop_unstable");
    }
}

TEST(H2BlockTriangular, SensitivitiesGiveTheGeneralGradient) {
    // <J_A, dA> + <J_B, dB> + <J_C, dC> must equal h2_squared's adjoint gradient, block sizes
    // with real and complex eigenvalue blocks on both sides.
    const auto [A11, A12, A22, A, B, C, dA, dB, dC] = triangular_case(9, 6, 2, 3, 3, 11);
    const control::H2Result full = control::h2_squared(A, B, C, dA, dB, dC);
    const control::H2Sensitivities s = control::h2_sensitivities_block_triangular(A11, A12, A22, B, C);
    EXPECT_NEAR(s.J, full.J, 1e-12 * full.J);
    EXPECT_NEAR(s.spectral_abscissa, full.spectral_abscissa, 1e-10);
    for (int k = 0; k < 3; ++k) {
        const double d = s.J_A.cwiseProduct(dA[k]).sum() + s.J_B.cwiseProduct(dB[k]).sum() + s.J_C.cwiseProduct(dC[k]).sum();
        EXPECT_NEAR(d, full.gradient[k], 1e-11 * full.gradient.norm()) << "k = " << k;
    }
    const control::H2Sensitivities value_only = control::h2_sensitivities_block_triangular(A11, A12, A22, B, C, false);
    EXPECT_EQ(value_only.J, s.J);
    EXPECT_EQ(value_only.J_A.size(), 0);
}

TEST(H2BlockTriangular, BadlyScaledStatesKeepJAccurate) {
    // J is invariant under a state scaling A -> S^-1 A S, B -> S^-1 B, C -> C S (S diagonal keeps
    // A block triangular). Scalings spanning 1e-4..1e4, as in the coprime closed loop of
    // beam_pzt_6_3 (plant B2 ~ 4e-3 next to C2 ~ 9e4), cost an unbalanced Schur form about
    // eps ||S^-1 A S|| of accuracy; the balanced path keeps J and its sensitivities to rounding.
    const auto [A11, A12, A22, A, B, C, dA, dB, dC] = triangular_case(8, 6, 2, 3, 2, 5);
    const long n1 = A11.rows(), n2 = A22.rows(), n = n1 + n2;
    Vec s(n);
    for (long i = 0; i < n; ++i) s[i] = std::pow(10.0, -4.0 + 8.0 * static_cast<double>((i * 5) % n) / (n - 1));
    const Mat As = s.cwiseInverse().asDiagonal() * A * s.asDiagonal();
    const Mat Bs = s.cwiseInverse().asDiagonal() * B, Cs = C * s.asDiagonal();
    const control::H2Result reference = control::h2_squared(A, B, C, dA, dB, dC);
    const control::H2Sensitivities scaled = control::h2_sensitivities_block_triangular(
        As.topLeftCorner(n1, n1), As.topRightCorner(n1, n2), As.bottomRightCorner(n2, n2), Bs, Cs);
    EXPECT_NEAR(scaled.J, reference.J, 1e-12 * reference.J);
    // The sensitivities of the scaled system, mapped back (J_A -> S^-1 J_A S, J_B -> S^-1 J_B,
    // J_C -> J_C S), are the unscaled ones: they give the reference gradient.
    const Mat J_A = s.cwiseInverse().asDiagonal() * scaled.J_A * s.asDiagonal();
    const Mat J_B = s.cwiseInverse().asDiagonal() * scaled.J_B, J_C = scaled.J_C * s.asDiagonal();
    for (int k = 0; k < 2; ++k) {
        const double d = J_A.cwiseProduct(dA[k]).sum() + J_B.cwiseProduct(dB[k]).sum() + J_C.cwiseProduct(dC[k]).sum();
        EXPECT_NEAR(d, reference.gradient[k], 1e-10 * reference.gradient.norm()) << "k = " << k;
    }
    const control::H2Result blocks = control::h2_squared_block_triangular(
        As.topLeftCorner(n1, n1), As.topRightCorner(n1, n2), As.bottomRightCorner(n2, n2), Bs, Cs, {}, {}, {});
    EXPECT_NEAR(blocks.J, reference.J, 1e-12 * reference.J);
    const Mat Lc = s.asDiagonal() * blocks.Lc * s.asDiagonal();  // L_c of the unscaled system
    EXPECT_LT((Lc - reference.Lc).norm(), 1e-10 * reference.Lc.norm());
}

/// A 9 + 7 state case coupled by F G (rank 2) with a large row in A11 and a small column in A22
/// (the balancing D is then nontrivial), and its dense J_A from `dense`, a solver that formed all
/// of Y X at once.
struct LowRankCase {
    TriangularCase c;
    Mat F, G, J_A;
    control::detail::BlockTriangularH2 dense;
    void solve(control::detail::BlockTriangularH2& h2) const { h2.solve_low_rank(c.A11, F, G, c.A22, c.B, c.C); }
};
LowRankCase low_rank_case(unsigned seed) {
    LowRankCase r{triangular_case(9, 7, 2, 3, 0, seed), Mat::Random(9, 2), Mat::Random(2, 7), Mat(), {}};
    r.c.A11.row(1) *= 1e3;
    r.c.A22.col(2) *= 1e-3;
    r.solve(r.dense);
    r.dense.sensitivity(r.J_A);
    return r;
}

TEST(H2BlockTriangular, RowBlocksOfSensitivityProductsSkipZeroBlocks) {
    // sensitivity_rows_product against the dense J_A and against sensitivity_products, for every
    // row choice, both orientations, inputs with an empty (zero) top or bottom block (the observer
    // loop's [-C_K'; C_K'], [0; C2'], [B2; 0], [0; B_K]), by X and Y and by Y X. Badly scaled rows
    // make the balancing D nontrivial, so a wrong D^(+-1) on either side shows.
    LowRankCase c = low_rank_case(23);
    const Mat& J_A = c.J_A;
    control::detail::BlockTriangularH2 h2;
    c.solve(h2);  // Y X not formed yet: the X, Y path first
    const Mat W1 = Mat::Random(9, 3), W2 = Mat::Random(7, 3), none;
    for (const bool through_YX : {false, true}) {
        for (const bool transposed : {false, true}) {
            for (int zero = 0; zero < 3; ++zero) {  // 0: both blocks, 1: W1 empty, 2: W2 empty
                Mat W(16, 3);
                W.topRows(9) = zero == 1 ? Mat::Zero(9, 3) : W1;
                W.bottomRows(7) = zero == 2 ? Mat::Zero(7, 3) : W2;
                const Mat expected = transposed ? Mat(J_A.transpose() * W) : Mat(J_A * W);
                const Mat& top = zero == 1 ? none : W1;
                const Mat& bottom = zero == 2 ? none : W2;
                const double tol = 1e-12 * expected.norm();
                Mat rows;
                h2.sensitivity_rows_product(-1, transposed, top, bottom, rows, through_YX);
                EXPECT_LT((rows - expected).norm(), tol) << through_YX << transposed << zero;
                h2.sensitivity_rows_product(0, transposed, top, bottom, rows, through_YX);
                EXPECT_LT((rows - expected.topRows(9)).norm(), tol) << through_YX << transposed << zero;
                h2.sensitivity_rows_product(1, transposed, top, bottom, rows, through_YX);
                EXPECT_LT((rows - expected.bottomRows(7)).norm(), tol) << through_YX << transposed << zero;
                Mat JW, JtV;
                c.dense.sensitivity_products(W, W, JW, JtV);
                EXPECT_LT(((transposed ? JtV : JW) - expected).norm(), tol);
            }
        }
    }
    // Y X from the blocks formed one by one above (through_YX formed all four): the dense J_A again.
    Mat completed;
    h2.sensitivity(completed);
    EXPECT_LT((completed - J_A).norm(), 1e-14 * J_A.norm());
    Mat rows;
    EXPECT_THROW(h2.sensitivity_rows_product(0, false, Mat::Random(8, 3), none, rows, false), Error);
    EXPECT_THROW(h2.sensitivity_rows_product(2, false, W1, W2, rows, false), Error);
}

TEST(H2BlockTriangular, YXBlocksFormedForSomeProductsAreCompletedAndReused) {
    // Y X formed in part (the top row blocks, by one sensitivity_rows_product), then completed by
    // sensitivity (form_YX forms the two missing blocks), then used by sensitivity_products with
    // more columns than states, by sensitivity_rows_product without through_YX, and by
    // sensitivity_block; sensitivity_block also without Y X, where it forms only its block.
    const LowRankCase c = low_rank_case(37);
    const Mat& J_A = c.J_A;
    const double tol = 1e-12 * J_A.norm();
    control::detail::BlockTriangularH2 h2;
    c.solve(h2);
    const Mat W1 = Mat::Random(9, 3), W2 = Mat::Random(7, 3), none;
    Mat W(16, 3);
    W << W1, W2;
    Mat rows;
    h2.sensitivity_rows_product(0, false, W1, W2, rows, true);  // Y X blocks (0, 0) and (0, 1)
    EXPECT_LT((rows - (J_A * W).topRows(9)).norm(), tol * W.norm());
    Mat completed;
    h2.sensitivity(completed);  // forms (1, 0) and (1, 1)
    EXPECT_LT((completed - J_A).norm(), 1e-14 * J_A.norm());
    const Mat Wp = Mat::Random(16, 9), Vp = Mat::Random(16, 8);  // 9 + 8 columns > 16 states
    Mat JW, JtV;
    h2.sensitivity_products(Wp, Vp, JW, JtV);
    EXPECT_LT((JW - J_A * Wp).norm(), tol * Wp.norm());
    EXPECT_LT((JtV - J_A.transpose() * Vp).norm(), tol * Vp.norm());
    Mat top_only(16, 3);
    top_only << W1, Mat::Zero(7, 3);
    h2.sensitivity_rows_product(-1, true, W1, none, rows, false);  // Y X is complete: used anyway
    EXPECT_LT((rows - J_A.transpose() * top_only).norm(), tol * W1.norm());
    Mat block;
    h2.sensitivity_block(1, 0, block);
    EXPECT_LT((block - J_A.bottomLeftCorner(7, 9)).norm(), tol);

    // sensitivity_block on a fresh solve (no Y X yet): each block against J_A, and a block asked
    // again (its Y X block kept) bit for bit the first answer.
    control::detail::BlockTriangularH2 blocks;
    c.solve(blocks);
    const long offset[2] = {0, 9}, size[2] = {9, 7};
    for (const auto& [i, j] : {std::pair{1, 1}, std::pair{1, 0}, std::pair{0, 0}, std::pair{0, 1}}) {
        blocks.sensitivity_block(i, j, block);
        EXPECT_LT((block - J_A.block(offset[i], offset[j], size[i], size[j])).norm(), tol) << i << j;
    }
    Mat again;
    blocks.sensitivity_block(1, 0, again);
    blocks.sensitivity_block(1, 0, block);
    EXPECT_EQ(again, block);
    blocks.sensitivity(completed);  // all four blocks were formed one by one
    EXPECT_LT((completed - J_A).norm(), 1e-14 * J_A.norm());

    // Both input blocks empty (zero) with k columns: zeros of the asked shape, not what `out` or
    // the work arrays (left nonzero by a product of the same shape first) held.
    for (const bool through_YX : {false, true}) {
        control::detail::BlockTriangularH2 fresh;
        c.solve(fresh);
        fresh.sensitivity_rows_product(-1, false, W1, W2, rows, through_YX);
        ASSERT_GT(rows.norm(), 0.0);
        rows = Mat::Constant(16, 3, std::numeric_limits<double>::quiet_NaN());
        fresh.sensitivity_rows_product(-1, false, Mat(0, 3), Mat(0, 3), rows, through_YX);
        EXPECT_EQ(rows, Mat::Zero(16, 3)) << through_YX;
        rows = Mat::Constant(7, 3, std::numeric_limits<double>::quiet_NaN());
        fresh.sensitivity_rows_product(1, true, none, Mat(0, 3), rows, through_YX);
        EXPECT_EQ(rows, Mat::Zero(7, 3)) << through_YX;
    }
}
