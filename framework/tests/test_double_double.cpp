// The double-double products of flexloc/double_double.hpp against 50-digit arithmetic
// (Boost.Multiprecision), on the residual of a Lyapunov equation whose terms cancel by ~1e11:
// the case the Gramian refinement of control::h2_squared runs on.
#include "flexloc/control.hpp"
#include "flexloc/double_double.hpp"

#include "core/sparse_double_double.hpp"

#include "control_reference.hpp"

#include <boost/multiprecision/cpp_bin_float.hpp>
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <utility>

namespace {

using flexloc::Mat;
using namespace flexloc::control;
using Big = boost::multiprecision::cpp_bin_float_50;
using BigMat = Eigen::Matrix<Big, Eigen::Dynamic, Eigen::Dynamic>;
using LongMat = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;

BigMat big(const Mat& M) { return M.cast<Big>(); }
BigMat big(const DoubleDoubleMat& M) {
    BigMat out = big(M.hi);
    if (M.lo.size() != 0) out += big(M.lo);
    return out;
}
double max_abs(const BigMat& M) { return static_cast<double>(M.cwiseAbs().maxCoeff()); }

// A stable, non-normal A with entries over 8 orders of magnitude, Q = B B', and L from the
// double-precision Lyapunov solver: R = A L + L A' + Q is ~1e-11 of its terms (measured 1.6e11).
struct Case {
    Mat A, B, L;
};
Case lyapunov_case(int n) {
    std::mt19937 rng(7);
    std::normal_distribution<double> normal;
    Case c;
    c.A = Mat::Zero(n, n);
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) c.A(i, j) = normal(rng) * std::pow(10.0, 4.0 * (j - i) / n);
    for (int i = 0; i < n; ++i) c.A(i, i) = -std::pow(10.0, 4.0 * i / n) - 1e-2;
    c.B = Mat::Zero(n, 2);
    for (int j = 0; j < 2; ++j)
        for (int i = 0; i < n; ++i) c.B(i, j) = normal(rng);
    c.L = flexloc::control::lyapunov(c.A, c.B * c.B.transpose());
    return c;
}

TEST(DoubleDouble, ProductIsAccurateWhereDoubleAndLongDoubleLoseDigits) {
    const Case c = lyapunov_case(24);
    const BigMat exact_AL = big(c.A) * big(c.L);
    DoubleDoubleMat AL;
    double_double_product(c.A, {c.L, {}}, AL);
    // Dot2: error <= eps |AL| + n eps^2 |A||L|; the bound in 50 digits, with a factor 4 to spare.
    const BigMat size = big(c.A).cwiseAbs() * big(c.L).cwiseAbs();
    const double eps = 0x1p-53;
    const BigMat error = (big(AL) - exact_AL).cwiseAbs();
    const BigMat bound = 4.0 * (eps * eps * exact_AL.cwiseAbs() + 24 * eps * eps * size);
    EXPECT_TRUE((error.array() <= bound.array()).all()) << "max error " << max_abs(error);

    // The residual, ~1e11 times smaller than its terms: double-double gets it to its last bits
    // (measured 6e-17 relative).
    DoubleDoubleMat Q;
    double_double_product(c.B, {c.B.transpose(), {}}, Q);
    const BigMat exact_Q = big(c.B) * big(c.B).transpose();
    EXPECT_LE(max_abs(big(Q) - exact_Q), 4.0 * eps * eps * max_abs(exact_Q));
    Mat R;
    symmetric_residual(AL, Q, R);
    EXPECT_TRUE(R == R.transpose());
    const BigMat exact_R = exact_AL + exact_AL.transpose() + exact_Q;
    const double r = max_abs(exact_R), residual_error = max_abs(big(R) - exact_R);
    EXPECT_GT(max_abs(exact_AL), 1e10 * r);  // the test case cancels (else it proves nothing)
    EXPECT_LT(residual_error, 1e-13 * r);
    // The same residual in long double (the refinement before double-double): 9e-8 relative.
    const LongMat Al = c.A.cast<long double>(), Ll = c.L.cast<long double>(), Bl = c.B.cast<long double>();
    const LongMat ALl = Al * Ll;
    const LongMat Rl = ALl + ALl.transpose() + Bl * Bl.transpose();
    EXPECT_GT(max_abs(Rl.cast<Big>() - exact_R), 1e4 * residual_error);
}

TEST(DoubleDouble, AccumulationIsExactAndInnerProductAccurate) {
    const Case c = lyapunov_case(12);
    Mat E = 1e-14 * c.L;
    E(0, 1) = E(1, 0) = 3e-20;
    DoubleDoubleMat L{c.L, {}};
    add_to_double_double(L, E);
    add_to_double_double(L, E);
    EXPECT_EQ(max_abs(big(L) - (big(c.L) + 2 * big(E))), 0.0);
    EXPECT_TRUE(L.hi == L.hi.transpose() && L.lo == L.lo.transpose());
    EXPECT_TRUE((L.lo.cwiseAbs().array() <= 0x1p-53 * L.hi.cwiseAbs().array()).all());  // normalized

    // <X, L> cancelling to ~eps of its terms: X random, X_00 chosen to cancel the rest.
    std::mt19937 rng(3);
    std::normal_distribution<double> normal;
    DoubleDoubleMat X{Mat::NullaryExpr(12, 12, [&] { return normal(rng); }), {}};
    const BigMat Lb = big(L);
    Big rest = 0;
    for (Eigen::Index k = 1; k < X.hi.size(); ++k) rest += Big(X.hi(k)) * Lb(k);
    X.hi(0) = Big(-rest / Lb(0)).convert_to<double>();
    const Big exact = rest + Big(X.hi(0)) * Lb(0);
    const double size = static_cast<double>(big(X.hi).cwiseAbs().cwiseProduct(Lb.cwiseAbs()).sum());
    EXPECT_LT(static_cast<double>(abs(exact)), 1e-12 * size);  // it does cancel
    const double inner = double_double_inner(X, L);
    EXPECT_LE(static_cast<double>(abs(Big(inner) - exact)), 0x1p-53 * static_cast<double>(abs(exact)) + 1e-30 * size);
}

}  // namespace

namespace {

// The pieces exact_ares forms (5.28) with: Y = X1 - a2 (V W') + X3 with V, W in double-double,
// then Y + Y' rounded, against 50 digits (the sum cancels to ~1e-9 of its terms).
TEST(DoubleDouble, ProductSumsOfDoubleDoubleFactorsMatchFiftyDigits) {
    const Case c = lyapunov_case(16);
    const double a2 = 0.3;  // not a power of two: the scaling must be exact too
    DoubleDoubleMat V, W, Y, P;
    double_double_product(c.L, {c.B, {}}, V);                      // L B, 16 x 2
    double_double_product(c.A.transpose(), {c.B, {}}, W);          // A' B
    double_double_product(c.A, {c.L, {}}, Y);                      // A L
    double_double_product(V, transposed(W), P);                    // (L B)(A' B)' (both double-double)
    const BigMat V_exact = big(c.L) * big(c.B), W_exact = big(c.A).transpose() * big(c.B);
    EXPECT_LE(max_abs(big(V) - V_exact), 1e-30 * max_abs(V_exact));
    add_to_double_double(Y, P, -a2);
    add_to_double_double(Y, P, a2);  // back: Y = A L up to double-double rounding of the larger term
    EXPECT_LE(max_abs(big(Y) - big(c.A) * big(c.L)),
              1e-28 * (max_abs(BigMat(big(c.A) * big(c.L))) + a2 * max_abs(big(P))));
    add_to_double_double(Y, P, -a2);
    Mat R;
    symmetric_residual(Y, {}, R);  // empty Q: zero
    EXPECT_TRUE(R == R.transpose());
    const BigMat Y_exact = big(c.A) * big(c.L) - Big(a2) * V_exact * W_exact.transpose();
    const BigMat R_exact = Y_exact + Y_exact.transpose();
    EXPECT_LE(max_abs(big(R) - R_exact), 1e-15 * max_abs(R_exact) + 1e-30 * max_abs(Y_exact));
}

// J = trace(C L C') with A L + L A' + B B' = 0 solved through the Kronecker system in 50 digits.
Big reference_h2(const Mat& A, const Mat& B, const Mat& C) {
    const Eigen::Index n = A.rows();
    const BigMat a = big(A), Q = big(B) * big(B).transpose();
    BigMat K = BigMat::Zero(n * n, n * n);
    Eigen::Matrix<Big, Eigen::Dynamic, 1> rhs(n * n);
    for (Eigen::Index j = 0; j < n; ++j)
        for (Eigen::Index i = 0; i < n; ++i) {
            const Eigen::Index r = i + j * n;
            for (Eigen::Index k = 0; k < n; ++k) {
                K(r, k + j * n) += a(i, k);  // (A L)_ij
                K(r, i + k * n) += a(j, k);  // (L A')_ij
            }
            rhs(r) = -Q(i, j);
        }
    const Eigen::Matrix<Big, Eigen::Dynamic, 1> x = K.partialPivLu().solve(rhs);
    const BigMat L = Eigen::Map<const BigMat>(x.data(), n, n);
    return (big(C) * L * big(C).transpose()).trace();
}

// h2_squared (double Schur solve + double-double refinement) on non-normal A whose entries
// spread over 8..14 orders of magnitude: J to the last bits of a 50-digit solve; SB03MD
// (control::lyapunov, no refinement) loses 4e-11..2e-7; the long-double refinement lost 5e-7 at
// spread 14, a stop test in the balanced coordinates 6e-12 at spread 12.
TEST(DoubleDouble, RefinedH2MatchesFiftyDigitsWhereTheDoubleSolveDoesNot) {
    for (double spread : {8.0, 10.0, 12.0, 14.0}) {
        const auto [A, B, C] = flexloc::test_support::graded_nonnormal_system(spread);
        const double exact = reference_h2(A, B, C).convert_to<double>();
        const double refined = flexloc::control::h2_squared(A, B, C, {}, {}, {}).J;
        const Mat L = flexloc::control::lyapunov(A, B * B.transpose());
        const double plain = (C * L * C.transpose()).trace();
        EXPECT_NEAR(refined, exact, 4e-16 * exact) << "spread " << spread;
        EXPECT_GT(std::abs(plain - exact), 1e-11 * exact) << "spread " << spread << ": the case is too easy";
    }
}

}  // namespace

namespace {

// The same Dot2 steps entry by entry, in the order k = 0, 1, ... (the definition the blocked
// kernel of double_double.cpp must reproduce bit for bit).
DoubleDoubleMat entrywise_dot2(const Mat& A, const Mat& X) {
    DoubleDoubleMat P{Mat::Zero(A.rows(), X.cols()), Mat::Zero(A.rows(), X.cols())};
    for (Eigen::Index j = 0; j < X.cols(); ++j)
        for (Eigen::Index i = 0; i < A.rows(); ++i) {
            double s = 0.0, c = 0.0;
            for (Eigen::Index k = 0; k < A.cols(); ++k) {
                const double p = A(i, k) * X(k, j), e = std::fma(A(i, k), X(k, j), -p);
                const double t = s + p, z = t - s;
                c += ((s - (t - z)) + (p - z)) + e;
                s = t;
            }
            P.hi(i, j) = s;
            P.lo(i, j) = c;
        }
    return P;
}

// Blocks of 8 rows x 2 columns, the leftover rows and column, a zero column: every case the
// kernel distinguishes, with exact zeros in X (the row-at-a-time loop skips those).
TEST(DoubleDouble, BlockedProductEqualsEntrywiseDot2) {
    std::mt19937 rng(17);
    std::normal_distribution<double> normal;
    for (Eigen::Index rows : {1, 7, 8, 9, 16, 23, 40})
        for (Eigen::Index inner : {0, 1, 5, 33})
            for (Eigen::Index cols : {1, 2, 3, 6}) {
                Mat A(rows, inner), X(inner, cols);
                for (Eigen::Index k = 0; k < A.size(); ++k) A(k) = normal(rng) * std::pow(10.0, 6.0 * normal(rng));
                for (Eigen::Index k = 0; k < X.size(); ++k) X(k) = k % 5 == 2 ? 0.0 : normal(rng);
                if (cols == 6) X.col(3).setZero();  // its pair goes to the zero-skipping loop
                DoubleDoubleMat P;
                double_double_product(A, {X, {}}, P);
                const DoubleDoubleMat expected = entrywise_dot2(A, X);
                EXPECT_TRUE(P.hi == expected.hi && P.lo == expected.lo)
                    << rows << " x " << inner << " x " << cols;
            }
}

}  // namespace

namespace {

using flexloc::control::detail::SparseRows;

// The residual as symmetric_residual formed it entry by entry before it mirrored one triangle
// (the definition its bits must keep).
Mat entrywise_residual(const DoubleDoubleMat& P, const DoubleDoubleMat& Q) {
    const auto two_sum = [](double a, double b, double& s, double& e) {
        s = a + b;
        const double z = s - a;
        e = (a - (s - z)) + (b - z);
    };
    const Eigen::Index n = P.hi.rows();
    Mat R(n, n);
    for (Eigen::Index j = 0; j < n; ++j)
        for (Eigen::Index i = 0; i < n; ++i) {
            double t, e1, u, e2;
            two_sum(P.hi(i, j), P.hi(j, i), t, e1);
            two_sum(t, Q.hi.size() != 0 ? Q.hi(i, j) : 0.0, u, e2);
            double low = e1 + e2;
            if (P.lo.size() != 0) low += P.lo(i, j) + P.lo(j, i);
            if (Q.lo.size() != 0) low += Q.lo(i, j);
            R(i, j) = u + low;
        }
    return R;
}

// Random M with about `density` of its entries nonzero (over 12 orders of magnitude) and an
// exactly symmetric X.
std::pair<Mat, Mat> sparse_case(Eigen::Index n, double density, std::mt19937& rng) {
    std::normal_distribution<double> normal;
    std::uniform_real_distribution<double> uniform;
    Mat M = Mat::Zero(n, n), X(n, n);
    for (Eigen::Index k = 0; k < M.size(); ++k)
        if (uniform(rng) < density) M(k) = normal(rng) * std::pow(10.0, 2.0 * normal(rng));
    if (n > 2) M.row(n / 2).setZero();  // an empty row of the pattern
    for (Eigen::Index k = 0; k < X.size(); ++k) X(k) = normal(rng);
    X = (X + X.transpose()).eval();
    return {M, X};
}

// The product by M's nonzeros is the transpose of double_double_product's, to the bit, for every
// block width of its kernel (16, 8, 4 and the overlapping last block of 4; n < 4 entry by entry)
// and densities from a modal loop's to dense; with an X.lo part (added by DGEMM, as there) the
// same to the rounding of that addition.
TEST(DoubleDouble, SparseSymmetricProductIsTheTransposedDenseProduct) {
    std::mt19937 rng(23);
    for (Eigen::Index n : {1, 2, 3, 4, 5, 7, 8, 12, 15, 16, 17, 21, 30, 40, 42})
        for (double density : {0.2, 0.6, 1.0}) {
            SCOPED_TRACE(testing::Message() << n << " states, density " << density);
            const auto [M, X] = sparse_case(n, density, rng);
            SparseRows pattern;
            flexloc::control::detail::sparse_rows(M, pattern);
            EXPECT_EQ(static_cast<Eigen::Index>(pattern.columns.size()), (M.array() != 0.0).count());
            DoubleDoubleMat PT, P;
            Mat scratch;
            flexloc::control::detail::transposed_double_double_product_symmetric(pattern, {X, {}}, M, PT, scratch);
            double_double_product(M, {X, {}}, P);
            EXPECT_TRUE(PT.hi == P.hi.transpose() && PT.lo == P.lo.transpose());

            const Mat X_lo = 0x1p-60 * X;  // symmetric, as a refined Gramian's lo part
            flexloc::control::detail::transposed_double_double_product_symmetric(pattern, {X, X_lo}, M, PT, scratch);
            double_double_product(M, {X, X_lo}, P);
            EXPECT_TRUE(PT.hi == P.hi.transpose());
            const Mat lo_difference = PT.lo - P.lo.transpose();
            EXPECT_TRUE((lo_difference.array().abs() <= 0x1p-52 * P.lo.transpose().array().abs()).all());
        }
}

// symmetric_residual keeps the bits of the entry-by-entry residual, and gives them for P and P'.
TEST(DoubleDouble, SymmetricResidualIsTheSameForTheTransposedProduct) {
    for (int n : {1, 5, 16, 24}) {
        const Case c = lyapunov_case(n);
        DoubleDoubleMat AL, Q;
        double_double_product(c.A, {c.L, {}}, AL);
        double_double_product(c.B, {c.B.transpose(), {}}, Q);
        Mat R, RT;
        for (const DoubleDoubleMat& q : {Q, DoubleDoubleMat{Q.hi, {}}, DoubleDoubleMat{}}) {
            symmetric_residual(AL, q, R);
            symmetric_residual(transposed(AL), q, RT);
            EXPECT_TRUE(R == entrywise_residual(AL, q)) << n;
            EXPECT_TRUE(RT == R) << n;
        }
    }
}

}  // namespace
