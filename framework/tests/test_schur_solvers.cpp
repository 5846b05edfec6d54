// The LAPACK DTRSYL3 path of the quasi-triangular solvers (core/schur_solvers.hpp) against the
// hand-written Bartels-Stewart solvers, around SchurFactor::lapack_sylvester_from.
#include "core/schur_solvers.hpp"
#include "core/small_real_schur.hpp"

#include "control_reference.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/QR>

#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace {

using namespace flexloc::test_support;  // Mat, Vec
using flexloc::control::detail::lapack_quasi_triangular_sylvester;
using flexloc::control::detail::SchurFactor;
using flexloc::control::detail::solve_quasi_triangular_lyapunov;
using flexloc::control::detail::solve_quasi_triangular_sylvester;
using flexloc::control::detail::solve_sylvester;

// The structure of the closed loops: lightly damped modes (zeta = 0.01, w_i = i^2) and, for odd
// n, one real pole, minus a rank-2 collocated feedback G G'.
Mat modal_closed_loop(std::mt19937& rng, Eigen::Index n) {
    Mat A = Mat::Zero(n, n);
    for (Eigen::Index i = 0; 2 * i + 1 < n; ++i) {
        const double w = static_cast<double>((i + 1) * (i + 1));
        A.block(2 * i, 2 * i, 2, 2) << 0.0, w, -w, -0.02 * w;
    }
    if (n % 2 == 1) A(n - 1, n - 1) = -3.0;
    const Mat G = random_matrix(rng, n, 2);
    return A - G * G.transpose();
}

SchurFactor modal_schur(std::mt19937& rng, Eigen::Index n) {
    SchurFactor f;
    f.factor(modal_closed_loop(rng, n), "test");
    return f;
}

double relative_difference(const Mat& X, const Mat& reference) { return (X - reference).norm() / reference.norm(); }

// The hand-written solvers in the orientation of the LAPACK call: P X + X Q' = C, or with
// `transposed` P' X + X Q = C on the reversed forms.
Mat hand_written_sylvester(const SchurFactor& p, const SchurFactor& q, const Mat& C, bool transposed) {
    Mat X = transposed ? Mat(C.reverse()) : C, row;
    if (transposed)
        solve_quasi_triangular_sylvester(p.reversed_schur, p.reversed_blocks, q.reversed_schur, q.reversed_blocks, X,
                                         row);
    else
        solve_quasi_triangular_sylvester(p.schur, p.blocks, q.schur, q.blocks, X, row);
    return transposed ? Mat(X.reverse()) : X;
}

TEST(SchurSolvers, Dtrsyl3MatchesTheHandWrittenSylvesterSolver) {
    std::mt19937 rng(1503);
    constexpr Eigen::Index from = SchurFactor::lapack_sylvester_from;
    const std::vector<std::pair<Eigen::Index, Eigen::Index>> sizes = {
        {from - 1, from - 1}, {from, from}, {from + 1, from}, {from, 2 * from + 1}, {201, 201}};
    for (const auto& [m, n] : sizes) {
        const SchurFactor p = modal_schur(rng, m), q = modal_schur(rng, n);
        const Mat C = random_matrix(rng, m, n);
        for (const bool transposed : {false, true}) {
            const Mat reference = hand_written_sylvester(p, q, C, transposed);
            Mat X = C, backup;
            ASSERT_TRUE(lapack_quasi_triangular_sylvester(p.schur, q.schur, transposed, X, backup));
            EXPECT_LT(relative_difference(X, reference), 1e-12) << m << " x " << n << " transposed " << transposed;
            // What BlockTriangularH2 calls: DTRSYL3 from the threshold on, the hand-written solver below.
            Mat Y = C, row, scratch;
            solve_sylvester(p, q, Y, transposed, row, scratch);
            EXPECT_LT(relative_difference(Y, reference), 1e-12) << m << " x " << n << " transposed " << transposed;
            const Mat residual = transposed ? Mat(p.schur.transpose() * Y + Y * q.schur - C)
                                            : Mat(p.schur * Y + Y * q.schur.transpose() - C);
            EXPECT_LT(residual.norm() / ((p.schur.norm() + q.schur.norm()) * Y.norm()), 1e-15) << m << " x " << n;
        }
    }
}

TEST(SchurSolvers, Dtrsyl3MatchesTheHandWrittenLyapunovSolver) {
    // Lyapunov equations stay hand-written (they use the symmetry, DTRSYL3 does not); DTRSYL3 on
    // S X + X S' = C and S' X + X S = C solves the same equations.
    std::mt19937 rng(1504);
    for (const Eigen::Index n : {SchurFactor::lapack_sylvester_from, Eigen::Index{201}}) {
        const SchurFactor f = modal_schur(rng, n);
        const Mat R = random_matrix(rng, n, n), C = R * R.transpose();
        for (const bool transposed : {false, true}) {
            Mat reference = C, row;
            f.solve_lyapunov(reference, transposed, row);
            Mat X = C, backup;
            ASSERT_TRUE(lapack_quasi_triangular_sylvester(f.schur, f.schur, transposed, X, backup));
            EXPECT_LT(relative_difference(X, reference), 1e-12) << "n = " << n << " transposed " << transposed;
        }
    }
}

TEST(SchurSolvers, Dtrsyl3OnASingularEquationLeavesItToTheHandWrittenSolver) {
    // S X - X S' = C is singular (lambda_i - lambda_i = 0): DTRSYL3 perturbs (INFO = 1), which is
    // reported, with the right-hand side restored.
    std::mt19937 rng(1505);
    const SchurFactor f = modal_schur(rng, SchurFactor::lapack_sylvester_from);
    const Mat minus_schur = -f.schur, C = random_matrix(rng, f.schur.rows(), f.schur.rows());
    Mat X = C, backup;
    EXPECT_FALSE(lapack_quasi_triangular_sylvester(f.schur, minus_schur, false, X, backup));
    EXPECT_EQ(X, C);
}

TEST(SchurSolvers, HandWrittenSolversHandleEveryPairOfBlockSizes) {
    // The 1x1 and 2x2 Kronecker solves are unrolled per pair of block sizes (1,1), (1,2), (2,1),
    // (2,2): a Schur form with real poles among the complex pairs reaches all four, in both
    // orientations, checked by the residual and against DTRSYL3.
    std::mt19937 rng(1506);
    auto mixed_schur = [&](Eigen::Index pairs, std::vector<double> reals) {
        const Eigen::Index n = 2 * pairs + static_cast<Eigen::Index>(reals.size());
        Mat A = Mat::Zero(n, n);
        for (Eigen::Index i = 0; i < pairs; ++i) {
            const double w = static_cast<double>((i + 1) * (i + 1));
            A.block(2 * i, 2 * i, 2, 2) << 0.0, w, -w, -0.02 * w;
        }
        for (std::size_t r = 0; r < reals.size(); ++r) A(2 * pairs + r, 2 * pairs + r) = reals[r];
        const Mat G = 0.3 * random_matrix(rng, n, 2);
        SchurFactor f;
        f.factor(A - G * G.transpose(), "test");
        return f;
    };
    auto has_block_sizes = [](const SchurFactor& f) {
        bool one = false, two = false;
        for (std::size_t b = 0; b + 1 < f.blocks.size(); ++b) (f.blocks[b + 1] - f.blocks[b] == 1 ? one : two) = true;
        return one && two;
    };
    const SchurFactor p = mixed_schur(3, {-0.5, -2.0, -7.0}), q = mixed_schur(2, {-1.5, -4.0});
    ASSERT_TRUE(has_block_sizes(p) && has_block_sizes(q));
    const Eigen::Index m = p.schur.rows(), n = q.schur.rows();
    for (const bool transposed : {false, true}) {
        const Mat C = random_matrix(rng, m, n);
        const Mat X = hand_written_sylvester(p, q, C, transposed);
        const Mat residual = transposed ? Mat(p.schur.transpose() * X + X * q.schur - C)
                                        : Mat(p.schur * X + X * q.schur.transpose() - C);
        EXPECT_LT(residual.norm() / ((p.schur.norm() + q.schur.norm()) * X.norm()), 1e-15) << transposed;
        Mat reference = C, backup;
        ASSERT_TRUE(lapack_quasi_triangular_sylvester(p.schur, q.schur, transposed, reference, backup));
        EXPECT_LT(relative_difference(X, reference), 1e-12) << transposed;

        const Mat R = random_matrix(rng, m, m), S = R * R.transpose();
        Mat Y = S, row;
        p.solve_lyapunov(Y, transposed, row);
        const Mat lyapunov_residual = transposed ? Mat(p.schur.transpose() * Y + Y * p.schur - S)
                                                 : Mat(p.schur * Y + Y * p.schur.transpose() - S);
        EXPECT_LT(lyapunov_residual.norm() / (2.0 * p.schur.norm() * Y.norm()), 1e-15) << transposed;
        EXPECT_TRUE(Y.isApprox(Y.transpose(), 0.0)) << "the Lyapunov solution is exactly symmetric";
        Mat lyapunov_reference = S;
        ASSERT_TRUE(lapack_quasi_triangular_sylvester(p.schur, p.schur, transposed, lyapunov_reference, backup));
        EXPECT_LT(relative_difference(Y, lyapunov_reference), 1e-12) << transposed;
    }
}

TEST(SchurSolvers, FactoredLyapunovSolverMatchesTheEigenBlockVersion) {
    // care_simplified_newton's solver: the same block equations in another order, with the
    // Kronecker systems eliminated once. Odd n ends the Schur form with a real pole, so 1x1 and 2x2
    // blocks meet in both positions (the reversed form has it first); two right-hand sides per
    // factorization. Checked by the residual, against solve_quasi_triangular_lyapunov, and for
    // exact symmetry.
    using flexloc::control::detail::QuasiTriangularLyapunovSolver;
    std::mt19937 rng(1507);
    for (const Eigen::Index n : {1, 2, 3, 5, 8, 21, 40}) {
        const SchurFactor f = modal_schur(rng, n);
        for (const bool reversed : {false, true}) {
            const Mat& schur = reversed ? f.reversed_schur : f.schur;
            const std::vector<Eigen::Index>& blocks = reversed ? f.reversed_blocks : f.blocks;
            QuasiTriangularLyapunovSolver solver;
            solver.factor(schur, blocks);
            for (int rhs = 0; rhs < 2; ++rhs) {
                const Mat R = random_matrix(rng, n, n), C = R * R.transpose();
                Mat X = C, work, reference = C, row;
                solver.solve(X, work);
                solve_quasi_triangular_lyapunov(schur, blocks, reference, row);
                const Mat residual = schur * X + X * schur.transpose() - C;
                EXPECT_LT(residual.norm() / (2.0 * schur.norm() * X.norm()), 1e-15) << "n = " << n;
                EXPECT_LT(relative_difference(X, reference), 1e-13) << "n = " << n;
                EXPECT_TRUE(X.isApprox(X.transpose(), 0.0)) << "n = " << n << ": exactly symmetric";
            }
        }
    }
}

}  // namespace

namespace {

using flexloc::control::detail::blas_product;

// BLAS DGEMM behind blas_product against Eigen's products, every transpose combination, with and
// without accumulation, and the empty inner dimension (C = beta C, zeros for beta = 0).
TEST(BlasProduct, MatchesEigenProducts) {
    std::mt19937 rng(23);
    const Mat A = random_matrix(rng, 7, 5), B = random_matrix(rng, 5, 9), At = A.transpose(), Bt = B.transpose();
    const Mat expected = A * B, start = random_matrix(rng, 7, 9);
    const double size = expected.norm();
    Mat C;
    for (int transposes = 0; transposes < 4; ++transposes) {
        const bool ta = transposes & 1, tb = transposes & 2;
        blas_product(ta ? At : A, ta, tb ? Bt : B, tb, C);
        EXPECT_LE((C - expected).norm(), 1e-14 * size) << transposes;
    }
    C = start;
    blas_product(A, false, B, false, C, -2.0, 1.0);
    EXPECT_LE((C - (start - 2.0 * expected)).norm(), 1e-14 * (size + start.norm()));
    const Mat empty_left(7, 0), empty_right(0, 9);
    C = Mat::Constant(7, 9, std::nan(""));
    blas_product(empty_left, false, empty_right, false, C);
    EXPECT_TRUE(C.isZero(0.0));
    C = start;
    blas_product(empty_left, false, empty_right, false, C, 1.0, 3.0);
    EXPECT_TRUE(C == 3.0 * start);
}

}  // namespace

namespace {

using flexloc::control::detail::CMat;
using Complex = std::complex<double>;

CMat random_complex(std::mt19937& rng, Eigen::Index rows, Eigen::Index cols) {
    std::normal_distribution<double> normal;
    CMat M(rows, cols);
    for (Eigen::Index j = 0; j < cols; ++j)
        for (Eigen::Index i = 0; i < rows; ++i) M(i, j) = Complex(normal(rng), normal(rng));
    return M;
}

// ZGEMM behind the complex blas_product against Eigen: every op ('N', 'T', 'C') on both sides,
// blocks with an outer stride as operands and as the result, a real expression cast to complex
// (evaluated by the Ref), accumulation with complex alpha and beta, and a shape mismatch thrown.
TEST(BlasProduct, ComplexMatchesEigenProducts) {
    std::mt19937 rng(29);
    const CMat A = random_complex(rng, 6, 4), B = random_complex(rng, 4, 5);
    const CMat expected = A * B;
    const double size = expected.norm();
    // op(stored) = A (B): the transpose is stored for 'T', the adjoint for 'C'.
    const auto stored = [](const CMat& M, char o) -> CMat {
        return o == 'N' ? M : o == 'T' ? CMat(M.transpose()) : CMat(M.adjoint());
    };
    for (char oa : {'N', 'T', 'C'})
        for (char ob : {'N', 'T', 'C'}) {
            const CMat As = stored(A, oa), Bs = stored(B, ob);
            CMat C(6, 5);
            blas_product(As, oa, Bs, ob, C);
            EXPECT_LE((C - expected).norm(), 1e-14 * size) << oa << ob;
        }
    // Blocks of larger matrices (outer strides 9 and 8) in and out, C = alpha A B + beta C.
    CMat big_A = random_complex(rng, 9, 7), big_C = random_complex(rng, 8, 8);
    big_A.block(2, 1, 6, 4) = A;
    const CMat start = big_C;
    const Complex alpha(0.5, -2.0), beta(-1.0, 0.25);
    blas_product(big_A.block(2, 1, 6, 4), 'N', B, 'N', big_C.block(1, 2, 6, 5), alpha, beta);
    CMat expected_C = start;
    expected_C.block(1, 2, 6, 5) = alpha * expected + beta * start.block(1, 2, 6, 5);
    EXPECT_LE((big_C - expected_C).norm(), 1e-14 * (big_C.norm() + size));
    // A real matrix cast to complex, as the eigen path passes B and C.
    const Mat real = random_matrix(rng, 4, 5);
    CMat C(6, 5);
    blas_product(A, 'N', real.cast<Complex>(), 'N', C);
    EXPECT_LE((C - A * real.cast<Complex>()).norm(), 1e-14 * C.norm());
    CMat wrong(5, 5);
    EXPECT_THROW(blas_product(A, 'N', B, 'N', wrong), std::invalid_argument);
}

}  // namespace

// The hand-written real Schur form (core/small_real_schur.hpp) behind SchurFactor::factor below
// SchurFactor::lapack_schur_from states.
namespace {

using flexloc::control::detail::small_real_schur;
using flexloc::control::detail::SmallSchurWork;

constexpr double eps = std::numeric_limits<double>::epsilon();

// What the quasi-triangular solvers and the eigenvalue read-off need of A = U S U': a small
// backward error, an orthogonal U, exact zeros below the subdiagonal, no two consecutive nonzero
// subdiagonal entries, and 2x2 blocks only for complex pairs, in standard form (equal diagonal,
// off-diagonal entries of opposite sign). Eigenvalues against Eigen's EigenSolver to within
// `eigenvalue_tolerance` ||A|| (each matched to the nearest unused one).
void expect_schur_form(const Mat& A, const SchurFactor& f, double eigenvalue_tolerance, const std::string& name) {
    SCOPED_TRACE(name);
    const Eigen::Index n = A.rows();
    const Mat& S = f.schur;
    const Mat& U = f.vectors;
    ASSERT_EQ(S.rows(), n);
    ASSERT_EQ(U.rows(), n);
    // stableNorm: the squares of the "tiny" and "huge" test matrices under- and overflow.
    const double scale = std::max(A.stableNorm(), std::numeric_limits<double>::min());
    const double bound = 10.0 * static_cast<double>(std::max<Eigen::Index>(n, 1)) * eps;
    EXPECT_LE(Mat(A - U * S * U.transpose()).stableNorm() / scale, bound);
    EXPECT_LE((U.transpose() * U - Mat::Identity(n, n)).norm(), bound);
    for (Eigen::Index j = 0; j < n; ++j)
        for (Eigen::Index i = j + 2; i < n; ++i) ASSERT_EQ(S(i, j), 0.0) << i << ", " << j;
    for (Eigen::Index i = 0; i + 1 < n; ++i) {
        if (S(i + 1, i) == 0.0) continue;
        EXPECT_TRUE(i + 2 >= n || S(i + 2, i + 1) == 0.0) << "consecutive subdiagonal entries at " << i;
        EXPECT_EQ(S(i, i), S(i + 1, i + 1)) << "block at " << i;
        EXPECT_NE(S(i, i + 1), 0.0) << "block at " << i;
        EXPECT_NE(std::signbit(S(i, i + 1)), std::signbit(S(i + 1, i))) << "block at " << i;
        ++i;
    }
    if (n == 0) return;
    const Eigen::VectorXcd reference = Eigen::EigenSolver<Mat>(A, false).eigenvalues();
    std::vector<bool> used(static_cast<std::size_t>(n), false);
    for (Eigen::Index i = 0; i < n; ++i) {
        const std::complex<double> lambda(f.wr[i], f.wi[i]);
        Eigen::Index nearest = -1;
        for (Eigen::Index j = 0; j < n; ++j)
            if (!used[static_cast<std::size_t>(j)] &&
                (nearest < 0 || std::abs(reference[j] - lambda) < std::abs(reference[nearest] - lambda)))
                nearest = j;
        used[static_cast<std::size_t>(nearest)] = true;
        EXPECT_LE(std::abs(reference[nearest] - lambda), eigenvalue_tolerance * scale) << "eigenvalue " << i;
    }
}

void expect_factors(const Mat& A, double eigenvalue_tolerance, const std::string& name) {
    SchurFactor f;
    f.factor(A, "test");
    expect_schur_form(A, f, eigenvalue_tolerance, name);
}

Mat random_orthogonal(std::mt19937& rng, Eigen::Index n) {
    return Eigen::HouseholderQR<Mat>(random_matrix(rng, n, n)).householderQ();
}

TEST(SmallRealSchur, RandomAndModalMatrices) {
    std::mt19937 rng(1311);
    for (const Eigen::Index n : {1, 2, 3, 4, 5, 7, 10, 21, 40, 41, 74}) {
        for (int trial = 0; trial < 3; ++trial) expect_factors(random_matrix(rng, n, n), 1e-9, "random " + std::to_string(n));
        expect_factors(modal_closed_loop(rng, n), 1e-10, "modal " + std::to_string(n));
    }
}

TEST(SmallRealSchur, RepeatedAndClusteredEigenvalues) {
    std::mt19937 rng(1312);
    for (const Eigen::Index n : {6, 21, 40}) {
        const Mat Q = random_orthogonal(rng, n);
        Vec repeated(n), clustered(n);
        for (Eigen::Index i = 0; i < n; ++i) {
            repeated[i] = i < n / 2 ? 1.0 : -2.0;
            clustered[i] = 1.0 + 1e-10 * static_cast<double>(i);
        }
        expect_factors(Q * repeated.asDiagonal() * Q.transpose(), 1e-12, "repeated " + std::to_string(n));
        expect_factors(Q * clustered.asDiagonal() * Q.transpose(), 1e-12, "clustered " + std::to_string(n));
        // Repeated complex pairs: n / 2 copies of [0 1; -1 0] (and a real 0.5), rotated.
        Mat rotations = Mat::Zero(n, n);
        for (Eigen::Index i = 0; 2 * i + 1 < n; ++i) rotations.block(2 * i, 2 * i, 2, 2) << 0.0, 1.0, -1.0, 0.0;
        if (n % 2 == 1) rotations(n - 1, n - 1) = 0.5;
        expect_factors(Q * rotations * Q.transpose(), 1e-12, "repeated pairs " + std::to_string(n));
        // A Jordan block: eigenvalues only to ~eps^(1/n), the backward error still to ~eps.
        Mat jordan = 2.0 * Mat::Identity(n, n);
        for (Eigen::Index i = 0; i + 1 < n; ++i) jordan(i, i + 1) = 1.0;
        expect_factors(Q * jordan * Q.transpose(), 0.5, "Jordan " + std::to_string(n));
    }
}

TEST(SmallRealSchur, SpecialStructures) {
    std::mt19937 rng(1313);
    expect_factors(Mat(0, 0), 0.0, "empty");
    expect_factors(Mat::Constant(1, 1, -4.5), 0.0, "1x1");
    expect_factors(Mat::Zero(5, 5), 0.0, "zero");
    const Mat upper = random_matrix(rng, 12, 12).triangularView<Eigen::Upper>();
    expect_factors(upper, 1e-9, "upper triangular");
    Mat block(2, 2);
    for (const auto& [entries, name] : std::vector<std::pair<std::array<double, 4>, std::string>>{
             {{1.0, 2.0, -3.0, 4.0}, "complex pair"},
             {{1.0, 2.0, 3.0, 4.0}, "real pair"},
             {{0.0, 1.0, -1.0, 0.0}, "standard already"},
             {{0.0, 0.0, 1.0, 0.0}, "nilpotent"},
             {{1.0, 0.0, 2.0, 3.0}, "lower triangular"},
             {{2.0, 1.0, 1e-17, 2.0}, "nearly defective"},
             {{1.0, 1e-300, -1e-300, 1.0}, "tiny pair"}}) {
        block << entries[0], entries[1], entries[2], entries[3];
        expect_factors(block, 1e-7, name);
    }
    // The cyclic shift: the standard shifts (the trailing 2x2 block's eigenvalues, zero) make no
    // progress, the exceptional shifts must.
    for (const Eigen::Index n : {4, 8, 21}) {
        Mat cyclic = Mat::Zero(n, n);
        for (Eigen::Index i = 0; i + 1 < n; ++i) cyclic(i + 1, i) = 1.0;
        cyclic(0, n - 1) = 1.0;
        expect_factors(cyclic, 1e-12, "cyclic " + std::to_string(n));
    }
    // Block triangular with 2x2 blocks on the diagonal, and badly scaled matrices.
    Mat blocks = random_matrix(rng, 10, 10).triangularView<Eigen::Upper>();
    for (Eigen::Index i = 0; i + 1 < 10; i += 2) blocks(i + 1, i) = -blocks(i, i + 1);
    expect_factors(blocks, 1e-9, "2x2 blocks on the diagonal");
    const Mat random = random_matrix(rng, 21, 21);
    expect_factors(1e-200 * random, 1e-9, "tiny");
    expect_factors(1e200 * random, 1e-9, "huge");
    Vec grading(21);
    for (Eigen::Index i = 0; i < 21; ++i) grading[i] = std::pow(10.0, -static_cast<double>(i) / 2.0);
    expect_factors(grading.asDiagonal() * random * grading.asDiagonal(), 1e-9, "graded");
}

// Both sides of SchurFactor::lapack_schur_from (the hand-written form below, DGEES from there):
// the same structure, standard 2x2 blocks and accuracy.
TEST(SmallRealSchur, BothSidesOfTheLapackThreshold) {
    std::mt19937 rng(1316);
    constexpr Eigen::Index from = SchurFactor::lapack_schur_from;
    for (const Eigen::Index n : {from - 1, from}) {
        expect_factors(random_matrix(rng, n, n), 1e-9, "random " + std::to_string(n));
        expect_factors(modal_closed_loop(rng, n), 1e-10, "modal " + std::to_string(n));
    }
}

// Factorizations of different sizes through one SchurFactor reuse its storage correctly.
TEST(SmallRealSchur, ReusedFactorAcrossSizes) {
    std::mt19937 rng(1314);
    SchurFactor f;
    for (const Eigen::Index n : {21, 5, 40, 21, 2}) {
        const Mat A = modal_closed_loop(rng, n);
        f.factor(A, "test");
        expect_schur_form(A, f, 1e-10, "reused " + std::to_string(n));
    }
}

TEST(SmallRealSchur, ReportsFailureToConverge) {
    std::mt19937 rng(1315);
    Mat A = random_matrix(rng, 10, 10), U;
    SmallSchurWork work;
    Mat S = A;
    EXPECT_FALSE(small_real_schur(S, U, work, /*iteration_cap=*/0));
    S = A;
    EXPECT_TRUE(small_real_schur(S, U, work));
    // A NaN is reported, never turned into the Schur form of another matrix: in a dense matrix,
    // below the subdiagonal of a block-diagonal one (a Householder tail of NaN and zeros, whose
    // norm std::max would take as 0) and in already triangular structure (deflated at once).
    A(3, 4) = std::numeric_limits<double>::quiet_NaN();
    SchurFactor f;
    expect_numerical_error([&] { f.factor(A, "test"); }, "lyapunov_schur_failed", "NaN or infinite entry");
    Mat modal = Mat::Zero(8, 8);
    for (int k = 0; k < 8; k += 2) modal.block(k, k, 2, 2) << -0.01, 1.0 + k, -(1.0 + k), -0.01;
    for (const auto& [row, col] : {std::pair{5, 0}, std::pair{4, 4}, std::pair{0, 7}}) {
        Mat bad = modal;
        bad(row, col) = std::numeric_limits<double>::quiet_NaN();
        S = bad;
        EXPECT_FALSE(small_real_schur(S, U, work)) << "NaN at (" << row << ", " << col << ")";
        bad(row, col) = std::numeric_limits<double>::infinity();
        S = bad;
        EXPECT_FALSE(small_real_schur(S, U, work)) << "Inf at (" << row << ", " << col << ")";
    }
}

}  // namespace

namespace {

using flexloc::control::detail::balance_diagonally;
using flexloc::control::detail::lapack_balance_diagonally;

// The hand-written balancing against DGEBAL 'S' itself: the same D and the same balanced matrix,
// bit for bit (both scale by powers of two, so any difference would be a different decision).
void expect_balancing_matches_lapack(const Mat& A, const std::string& what) {
    Mat ours = A, lapack = A;
    const Vec d_ours = balance_diagonally(ours), d_lapack = lapack_balance_diagonally(lapack);
    ASSERT_EQ(d_ours.size(), d_lapack.size()) << what;
    for (Eigen::Index k = 0; k < d_ours.size(); ++k) EXPECT_EQ(d_ours(k), d_lapack(k)) << what << ", d(" << k << ")";
    for (Eigen::Index j = 0; j < A.cols(); ++j)
        for (Eigen::Index i = 0; i < A.rows(); ++i)
            if (!(std::isnan(ours(i, j)) && std::isnan(lapack(i, j)))) {
                EXPECT_EQ(ours(i, j), lapack(i, j)) << what << ", entry (" << i << ", " << j << ")";
            }
}

}  // namespace

TEST(BalanceDiagonally, MatchesLapackDgebalOnGradedModalAndStructuredMatrices) {
    std::mt19937 rng(20261225);
    std::normal_distribution<double> normal;
    std::uniform_int_distribution<int> exponent(-60, 60);
    for (const Eigen::Index n : {1, 2, 3, 7, 21, 40, 75, 101}) {
        for (int trial = 0; trial < 6; ++trial) {
            Mat R(n, n);
            for (Eigen::Index j = 0; j < n; ++j)
                for (Eigen::Index i = 0; i < n; ++i) R(i, j) = normal(rng);
            // A graded similarity by non-powers of two (10^k): the balancing has to undo it.
            Vec g(n);
            for (Eigen::Index k = 0; k < n; ++k) g(k) = std::pow(10.0, exponent(rng) / 6.0);
            const Mat graded = g.asDiagonal().inverse() * R * g.asDiagonal();
            expect_balancing_matches_lapack(graded, "graded n = " + std::to_string(n));
            // Sparse: rows and columns with zeros, a zero row and a zero column.
            Mat sparse = graded;
            for (Eigen::Index j = 0; j < n; ++j)
                for (Eigen::Index i = 0; i < n; ++i)
                    if ((i * 7 + j * 3 + trial) % 4 != 0) sparse(i, j) = 0.0;
            if (n > 2) {
                sparse.row(1).setZero();
                sparse.col(n - 1).setZero();
            }
            expect_balancing_matches_lapack(sparse, "sparse n = " + std::to_string(n));
        }
        // A modal closed loop: 2x2 blocks [0 1; -w^2 -2 zeta w] over 1e0..1e3 rad/s, a rank-2 update.
        Mat modal = Mat::Zero(n, n);
        for (Eigen::Index k = 0; k + 1 < n; k += 2) {
            const double w = std::pow(10.0, 3.0 * static_cast<double>(k) / static_cast<double>(n));
            modal(k, k + 1) = 1.0;
            modal(k + 1, k) = -w * w;
            modal(k + 1, k + 1) = -2e-3 * w;
        }
        if (n % 2 == 1) modal(n - 1, n - 1) = -50.0;
        Mat U(n, 2), V(n, 2);
        for (Eigen::Index i = 0; i < n; ++i)
            for (int c = 0; c < 2; ++c) {
                U(i, c) = normal(rng);
                V(i, c) = 1e3 * normal(rng);
            }
        expect_balancing_matches_lapack(modal - U * V.transpose(), "modal n = " + std::to_string(n));
    }
    // Entries near the ends of the range, where DGEBAL's underflow and overflow guards decide.
    Mat extreme(3, 3);
    extreme << 1.0, 1e-300, 1e300, 1e300, 1.0, 1e-300, 1e-300, 1e300, 1.0;
    expect_balancing_matches_lapack(extreme, "extreme");
    Mat tiny = 1e-310 * Mat::Ones(4, 4);
    tiny(0, 3) = 1e-200;
    expect_balancing_matches_lapack(tiny, "subnormal");
    Mat with_inf = Mat::Identity(3, 3);
    with_inf(0, 2) = std::numeric_limits<double>::infinity();
    with_inf(2, 1) = 3.0;
    expect_balancing_matches_lapack(with_inf, "infinite entry");
}

TEST(BalanceDiagonally, LeavesAMatrixWithANanUnchanged) {
    Mat A(3, 3);
    A << 1.0, 1e8, 0.0, 1e-8, 2.0, 1e6, 0.0, std::numeric_limits<double>::quiet_NaN(), 3.0;
    Mat ours = A;
    const Vec d = balance_diagonally(ours);
    EXPECT_EQ(d, Vec::Ones(3));
    for (Eigen::Index j = 0; j < 3; ++j)
        for (Eigen::Index i = 0; i < 3; ++i)
            if (!std::isnan(A(i, j))) {
                EXPECT_EQ(ours(i, j), A(i, j));
            }
    EXPECT_TRUE(std::isnan(ours(2, 1)));
    expect_balancing_matches_lapack(A, "NaN");  // DGEBAL refuses it as well (INFO = -3)
    Mat empty(0, 0);
    EXPECT_EQ(balance_diagonally(empty).size(), 0);
}

namespace {

// The Kronecker block update of the Lyapunov solver against the Eigen lazy product it replaced,
// to the bit: every pair of block sizes, blocks at the end (nothing to the right) and far from it,
// entries over 16 orders of magnitude, in double and long double.
template <class Matrix>
void expect_row_products_match_lazy_product() {
    using Scalar = typename Matrix::Scalar;
    std::mt19937 rng(29);
    std::normal_distribution<double> normal;
    for (Eigen::Index n : {2, 3, 5, 17, 40})
        for (Eigen::Index s : {1, 2})
            for (Eigen::Index q : {1, 2})
                for (Eigen::Index l0 = 0; l0 + q <= n; ++l0) {
                    Matrix S(n, n), row(2, n);
                    for (Eigen::Index k = 0; k < S.size(); ++k)
                        S(k) = static_cast<Scalar>(normal(rng) * std::pow(10.0, 4.0 * normal(rng)));
                    for (Eigen::Index k = 0; k < row.size(); ++k)
                        row(k) = static_cast<Scalar>(normal(rng) * std::pow(10.0, 4.0 * normal(rng)));
                    Matrix expected = row;
                    const Eigen::Index right = n - (l0 + q);
                    auto R = expected.topRows(s);
                    auto block = R.middleCols(l0, q);
                    if (right > 0) block -= R.rightCols(right).lazyProduct(S.block(l0, l0 + q, q, right).transpose());
                    flexloc::control::detail::subtract_row_products(row, s, S, l0, q);
                    EXPECT_TRUE(row == expected) << n << " states, block " << s << " x " << q << " at " << l0;
                }
}

TEST(SchurSolvers, RowProductsMatchTheLazyProductToTheBit) {
    expect_row_products_match_lazy_product<Mat>();
    expect_row_products_match_lazy_product<flexloc::control::detail::LongMat>();
}

}  // namespace

namespace {

using flexloc::control::detail::balanced_stable_subspace;
using flexloc::control::detail::StableSchurMethod;

struct StableSubspace {
    bool found = false;
    Mat U;
    double abscissa = 0.0, balanced_norm = 0.0;
};

StableSubspace stable_subspace(const Mat& H, Eigen::Index n, StableSchurMethod method) {
    StableSubspace s;
    s.found = balanced_stable_subspace(H, n, s.U, s.abscissa, s.balanced_norm, method);
    return s;
}

Mat hamiltonian(const Mat& A, const Mat& G, const Mat& Q) {
    const Eigen::Index n = A.rows();
    Mat H(2 * n, 2 * n);
    H << A, -G, -Q, -A.transpose();
    return H;
}

// X = U2 U1^-1 of the stable invariant subspace [U1; U2] (the CARE solution of the Hamiltonian).
Mat riccati_solution(const Mat& U) {
    const Eigen::Index n = U.cols();
    return Eigen::PartialPivLU<Mat>(U.topRows(n).transpose()).solve(Mat(U.bottomRows(n).transpose()));
}

TEST(BalancedStableSubspace, SmallSchurAndDtrsenGiveDgeesSortedSubspace) {
    // The modal closed loops (2n = 12 .. 74, the hand-written QR's range) with a rank-2 G and Q:
    // both sorted Schur forms give the subspace of SB02MD's CARE solution.
    std::mt19937 rng(31);
    for (Eigen::Index n : {6, 11, 21, 37}) {
        const Mat A = modal_closed_loop(rng, n), B = random_matrix(rng, n, 2), C = random_matrix(rng, 2, n);
        const Mat G = B * B.transpose(), Q = C.transpose() * C, H = hamiltonian(A, G, Q);
        const StableSubspace lapack = stable_subspace(H, n, StableSchurMethod::lapack_dgees);
        const StableSubspace small = stable_subspace(H, n, StableSchurMethod::small_qr_and_dtrsen);
        ASSERT_TRUE(lapack.found) << n;
        ASSERT_TRUE(small.found) << n;
        EXPECT_EQ(small.balanced_norm, lapack.balanced_norm) << n;
        EXPECT_NEAR(small.abscissa, lapack.abscissa, 1e-12 * lapack.balanced_norm) << n;
        const Mat reference = flexloc::control::care(A, G, Q);
        EXPECT_LT(relative_difference(riccati_solution(small.U), reference), 1e-11) << n;
        EXPECT_LT(relative_difference(riccati_solution(lapack.U), reference), 1e-11) << n;
        // The same subspace: the orthonormal bases' projectors agree.
        const Mat Ps = small.U * small.U.completeOrthogonalDecomposition().pseudoInverse();
        const Mat Pl = lapack.U * lapack.U.completeOrthogonalDecomposition().pseudoInverse();
        EXPECT_LT((Ps - Pl).norm(), 1e-10) << n;
    }
}

TEST(BalancedStableSubspace, SmallSchurAndDtrsenCountEigenvaluesNearTheAxisLikeDgees) {
    // A modal loop plus one state that G and Q reach at 1e-16 .. 1e-4: the Hamiltonian pair
    // +-sqrt(g q) = +-delta next to the axis. Both paths find n stable eigenvalues with abscissa
    // -delta where it is resolved; an undamped mode neither reaches (eigenvalues on the axis)
    // is refused by both.
    std::mt19937 rng(37);
    const Eigen::Index m = 15, n = m + 1;
    const Mat Am = modal_closed_loop(rng, m), Bm = random_matrix(rng, m, 2);
    for (double delta : {1e-4, 1e-6, 1e-8}) {
        Mat A = Mat::Zero(n, n), G = Mat::Zero(n, n), Q = Mat::Zero(n, n);
        A.topLeftCorner(m, m) = Am;
        G.topLeftCorner(m, m) = Bm * Bm.transpose();
        Q.topLeftCorner(m, m) = Mat::Identity(m, m);
        G(m, m) = Q(m, m) = delta;
        const Mat H = hamiltonian(A, G, Q);
        const StableSubspace lapack = stable_subspace(H, n, StableSchurMethod::lapack_dgees);
        const StableSubspace small = stable_subspace(H, n, StableSchurMethod::small_qr_and_dtrsen);
        ASSERT_TRUE(lapack.found) << delta;
        ASSERT_TRUE(small.found) << delta;
        EXPECT_NEAR(small.abscissa, -delta, 1e-3 * delta) << delta;
        EXPECT_NEAR(lapack.abscissa, -delta, 1e-3 * delta) << delta;
        EXPECT_LT(relative_difference(riccati_solution(small.U), riccati_solution(lapack.U)), 1e-8) << delta;
    }
    Mat A = Mat::Zero(n, n), G = Mat::Zero(n, n), Q = Mat::Zero(n, n);
    A.topLeftCorner(m, m) = Am;
    G.topLeftCorner(m, m) = Bm * Bm.transpose();
    Q.topLeftCorner(m, m) = Mat::Identity(m, m);
    A(m - 1, m - 1) = 0.0;  // an odd m: the real pole at -3 moved onto the axis, unreached
    G.row(m - 1).setZero();
    G.col(m - 1).setZero();
    Q.row(m - 1).setZero();
    Q.col(m - 1).setZero();
    A.row(m - 1).setZero();
    A.col(m - 1).setZero();
    const Mat H = hamiltonian(A, G, Q);
    EXPECT_FALSE(stable_subspace(H, n, StableSchurMethod::lapack_dgees).found);
    EXPECT_FALSE(stable_subspace(H, n, StableSchurMethod::small_qr_and_dtrsen).found);
}

}  // namespace
