// Real Schur factorizations and quasi-triangular Bartels-Stewart solvers (schur_solvers.hpp).
#include "core/schur_solvers.hpp"

#include "flexloc/errors.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cstddef>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>

// LAPACK: balance a general matrix (JOB = 'S': diagonal similarity only).
extern "C" void dgebal_(const char* job, const int* n, double* a, const int* lda, int* ilo, int* ihi, double* scale,
                        int* info, std::size_t job_len);
// LAPACK: real Schur form with Schur vectors (JOBVS = 'V'; SORT = 'N', or 'S' with SELECT).
extern "C" void dgees_(const char* jobvs, const char* sort, int (*select)(const double*, const double*), const int* n,
                       double* a, const int* lda, int* sdim, double* wr, double* wi, double* vs, const int* ldvs,
                       double* work, const int* lwork, int* bwork, int* info, std::size_t jobvs_len,
                       std::size_t sort_len);

// LAPACK: reorder a real Schur form T = Q' A Q so that the SELECTed eigenvalues lead (JOB = 'N':
// no condition numbers; COMPQ = 'V': Q updated). SELECT is a Fortran LOGICAL array.
extern "C" void dtrsen_(const char* job, const char* compq, const int* select, const int* n, double* t,
                        const int* ldt, double* q, const int* ldq, double* wr, double* wi, int* m, double* s,
                        double* sep, double* work, const int* lwork, int* iwork, const int* liwork, int* info,
                        std::size_t job_len, std::size_t compq_len);

// LAPACK 3.11: op(A) X + ISGN X op(B) = SCALE C, A and B upper quasi-triangular, level-3 blocked
// (workspace query with LIWORK = LDSWORK = -1: IWORK(1), SWORK(1) x SWORK(2)).
extern "C" void dtrsyl3_(const char* trana, const char* tranb, const int* isgn, const int* m, const int* n,
                         const double* a, const int* lda, const double* b, const int* ldb, double* c, const int* ldc,
                         double* scale, int* iwork, const int* liwork, double* swork, const int* ldswork, int* info,
                         std::size_t trana_len, std::size_t tranb_len);

// BLAS: C = alpha op(A) op(B) + beta C.
extern "C" void dgemm_(const char* transa, const char* transb, const int* m, const int* n, const int* k,
                       const double* alpha, const double* a, const int* lda, const double* b, const int* ldb,
                       const double* beta, double* c, const int* ldc, std::size_t transa_len, std::size_t transb_len);

// BLAS: C = alpha op(A) op(B) + beta C, complex.
extern "C" void zgemm_(const char* transa, const char* transb, const int* m, const int* n, const int* k,
                       const std::complex<double>* alpha, const std::complex<double>* a, const int* lda,
                       const std::complex<double>* b, const int* ldb, const std::complex<double>* beta,
                       std::complex<double>* c, const int* ldc, std::size_t transa_len, std::size_t transb_len);

namespace flexloc::control::detail {

namespace {

// An empty C, or an empty sum (inner = 0): C = beta C without BLAS, which for beta = 0 would
// leave C undefined. Returns true when nothing is left to multiply.
template <class Result, class Scalar>
bool trivial_product(Eigen::Index rows, Eigen::Index cols, Eigen::Index inner, Result& C, Scalar beta) {
    if (rows == 0 || cols == 0) return true;
    if (inner != 0) return false;
    if (beta == 0.0)
        C.setZero();
    else
        C *= beta;
    return true;
}

}  // namespace

namespace {

// C = alpha op(A) op(B) + beta C on (possibly strided) blocks by `gemm` (DGEMM or ZGEMM).
template <class M, class Scalar, class Gemm>
void gemm_on_blocks(const char* name, const Eigen::Ref<const M>& A, char op_A, const Eigen::Ref<const M>& B, char op_B,
                    Eigen::Ref<M>& C, Scalar alpha, Scalar beta, Gemm gemm) {
    const bool plain_A = op_A == 'N', plain_B = op_B == 'N';
    const Eigen::Index rows = plain_A ? A.rows() : A.cols(), inner = plain_A ? A.cols() : A.rows(),
                       cols = plain_B ? B.cols() : B.rows();
    if ((plain_B ? B.rows() : B.cols()) != inner || C.rows() != rows || C.cols() != cols)
        throw std::invalid_argument(fmt::format("flexloc::control::detail::{}: shapes {}x{} ({}) * {}x{} ({}) -> {}x{}", name,
                                                A.rows(), A.cols(), op_A, B.rows(), B.cols(), op_B, C.rows(), C.cols()));
    if (trivial_product(rows, cols, inner, C, beta)) return;
    const int m = static_cast<int>(rows), n = static_cast<int>(cols), k = static_cast<int>(inner);
    const int lda = static_cast<int>(std::max<Eigen::Index>(1, A.outerStride())),
              ldb = static_cast<int>(std::max<Eigen::Index>(1, B.outerStride())),
              ldc = static_cast<int>(std::max<Eigen::Index>(1, C.outerStride()));
    const char transa[2] = {op_A, 0}, transb[2] = {op_B, 0};
    gemm(transa, transb, &m, &n, &k, &alpha, A.data(), &lda, B.data(), &ldb, &beta, C.data(), &ldc, 1, 1);
}

}  // namespace

void blas_product(Eigen::Ref<const CMat> A, char op_A, Eigen::Ref<const CMat> B, char op_B, Eigen::Ref<CMat> C,
                  std::complex<double> alpha, std::complex<double> beta) {
    gemm_on_blocks<CMat>("blas_product", A, op_A, B, op_B, C, alpha, beta, zgemm_);
}

void blas_block_product(Eigen::Ref<const Mat> A, char op_A, Eigen::Ref<const Mat> B, char op_B, Eigen::Ref<Mat> C,
                        double alpha, double beta) {
    gemm_on_blocks<Mat>("blas_block_product", A, op_A, B, op_B, C, alpha, beta, dgemm_);
}

void blas_product(const Mat& A, bool transpose_A, const Mat& B, bool transpose_B, Mat& C, double alpha, double beta) {
    const Eigen::Index rows = transpose_A ? A.cols() : A.rows(), inner = transpose_A ? A.rows() : A.cols(),
                       cols = transpose_B ? B.rows() : B.cols();
    if (beta == 0.0) C.resize(rows, cols);
    if (trivial_product(rows, cols, inner, C, beta)) return;
    const int m = static_cast<int>(rows), n = static_cast<int>(cols), k = static_cast<int>(inner);
    const int lda = static_cast<int>(A.rows()), ldb = static_cast<int>(B.rows()), ldc = m;
    dgemm_(transpose_A ? "T" : "N", transpose_B ? "T" : "N", &m, &n, &k, &alpha, A.data(), &lda, B.data(), &ldb, &beta,
           C.data(), &ldc, 1, 1);
}

namespace {

// sqrt(sum x_k^2) of n entries `stride` apart: in double with four partial sums (the balancing
// below calls it O(n) times per sweep), in x87 extended precision where a square could overflow or
// lose digits to underflow. Either is within a few ulps of DNRM2, whose values DGEBAL only compares
// with powers of two of each other, so the decisions are DGEBAL's except at a tie to the ulp
// (test_schur_solvers compares the scalings bit for bit; none differed there or on the thesis
// configs).
double norm2(const double* x, Eigen::Index n, Eigen::Index stride) {
    double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
    Eigen::Index k = 0;
    for (; k + 4 <= n; k += 4) {
        const double* p = x + k * stride;
        s0 += p[0] * p[0];
        s1 += p[stride] * p[stride];
        s2 += p[2 * stride] * p[2 * stride];
        s3 += p[3 * stride] * p[3 * stride];
    }
    for (; k < n; ++k) s0 += x[k * stride] * x[k * stride];
    const double sum = (s0 + s1) + (s2 + s3);
    if (sum >= 1e-280 && sum <= 1e280) return std::sqrt(sum);
    long double wide = 0.0L;
    for (k = 0; k < n; ++k) {
        const long double v = x[k * stride];
        wide += v * v;
    }
    return static_cast<double>(std::sqrt(wide));
}

double max_abs(const double* x, Eigen::Index n, Eigen::Index stride) {
    double m = 0.0;
    for (Eigen::Index k = 0; k < n; ++k) m = std::max(m, std::abs(x[k * stride]));
    return m;
}

}  // namespace

// The scaling loop of LAPACK DGEBAL with JOB = 'S' (Parlett-Reinsch by 2-norms, LAPACK 3.5 to
// 3.11), written here because at the sizes of our loops (20-200 states) the library's per-row
// DNRM2/IDAMAX/DSCAL calls cost several times the arithmetic: row i and column i are scaled by a
// power of two f until neither the row nor the column norm can be brought closer to the other,
// sweeps repeat until no row is changed by at least 5 % of its norm sum. The same decisions as
// DGEBAL but at a tie to the ulp (test_schur_solvers compares the scalings), so the same D.
Vec balance_diagonally(Mat& A) {
    const Eigen::Index n = A.rows();
    Vec d = Vec::Ones(n);
    // DGEBAL refuses a NaN (INFO = -3) when a norm it forms is NaN: the same outcome, A unchanged.
    if (n == 0 || A.hasNaN()) return d;
    constexpr double radix = 2.0, factor = 0.95;
    // DLAMCH: safe minimum over precision (the machine epsilon times the radix).
    const double sfmin1 = std::numeric_limits<double>::min() / std::numeric_limits<double>::epsilon();
    const double sfmax1 = 1.0 / sfmin1, sfmin2 = sfmin1 * radix, sfmax2 = 1.0 / sfmin2;
    double* a = A.data();
    const Eigen::Index lda = A.outerStride();
    for (bool changed = true; changed;) {
        changed = false;
        for (Eigen::Index i = 0; i < n; ++i) {
            double* column = a + i * lda;
            double* row = a + i;
            double c = norm2(column, n, 1), r = norm2(row, n, lda);
            if (c == 0.0 || r == 0.0) continue;
            // The largest entries ca <= c, ra <= r only enter DGEBAL's guards against over- and
            // underflow, which with c, r in [1e-100, 1e100] cannot trigger (f stays within
            // sqrt(r / c), ra >= r / sqrt(n)): their defaults there take the same decisions.
            double ca = c, ra = r;
            if (!(c >= 1e-100 && c <= 1e100 && r >= 1e-100 && r <= 1e100)) {
                ca = max_abs(column, n, 1);
                ra = max_abs(row, n, lda);
            }
            double g = r / radix, f = 1.0;
            const double s = c + r;
            while (c < g && std::max({f, c, ca}) < sfmax2 && std::min({r, g, ra}) > sfmin2) {
                f *= radix;
                c *= radix;
                ca *= radix;
                r /= radix;
                g /= radix;
                ra /= radix;
            }
            g = c / radix;
            while (g >= r && std::max(r, ra) < sfmax2 && std::min({f, c, g, ca}) > sfmin2) {
                f /= radix;
                c /= radix;
                g /= radix;
                ca /= radix;
                r *= radix;
                ra *= radix;
            }
            if (c + r >= factor * s) continue;
            if (f < 1.0 && d(i) < 1.0 && f * d(i) <= sfmin1) continue;
            if (f > 1.0 && d(i) > 1.0 && d(i) >= sfmax1 / f) continue;
            d(i) *= f;
            changed = true;
            const double inverse = 1.0 / f;
            for (Eigen::Index k = 0; k < n; ++k) row[k * lda] *= inverse;
            for (Eigen::Index k = 0; k < n; ++k) column[k] *= f;
        }
    }
    return d;
}

Vec lapack_balance_diagonally(Mat& A) {
    const Eigen::Index n = A.rows();
    Vec d = Vec::Ones(n);
    if (n == 0) return d;
    const Mat original = A;
    const char job = 'S';
    const int nn = static_cast<int>(n), lda = static_cast<int>(n);
    int ilo = 0, ihi = 0, info = 0;
    dgebal_(&job, &nn, A.data(), &lda, &ilo, &ihi, d.data(), &info, 1);
    if (info != 0) {
        A = original;
        d.setOnes();
    }
    return d;
}

namespace {

// The Kronecker system (I_q (x) P_kk + Q_ll (x) I_s) vec Y = vec R of P_kk Y + Y Q_ll' = R (Y, R
// are s x q, s, q <= 2; P_kk = P(k0.., k0..), Q_ll = Q(l0.., l0..)) by Gaussian elimination with
// partial pivoting on a fixed array (these tiny solves run O(n^2) times: no library call
// overhead): factor_kronecker keeps the multipliers below the diagonal and records the pivot
// rows, solve_kronecker applies them to a right-hand side step by step, then back-substitutes.
// The block sizes are template arguments so that the compiler unrolls the elimination; the
// operations and their order are those of one loop over any size, so every size gives the same
// bits. A zero pivot means lambda_i + mu_j = 0; the callers check stability first, and any Inf/NaN
// produced here is caught by their finiteness checks.
template <int s, int q, class Matrix, class Scalar>
void factor_kronecker(const Matrix& P, Eigen::Index k0, const Matrix& Q, Eigen::Index l0, Scalar (&lu)[4][4],
                      int (&pivot)[4]) {
    constexpr int size = s * q;
    for (int r = 0; r < size; ++r)
        for (int c = 0; c < size; ++c) lu[r][c] = Scalar(0);
    for (int b = 0; b < q; ++b)
        for (int a = 0; a < s; ++a) {
            for (int c = 0; c < s; ++c) lu[b * s + a][b * s + c] += P(k0 + a, k0 + c);
            for (int d = 0; d < q; ++d) lu[b * s + a][d * s + a] += Q(l0 + b, l0 + d);
        }
    for (int col = 0; col < size; ++col) {
        int p = col;
        for (int r = col + 1; r < size; ++r)
            if (std::abs(lu[r][col]) > std::abs(lu[p][col])) p = r;
        pivot[col] = p;
        // Only the columns not yet eliminated: the multipliers of earlier columns stay in the rows
        // they were computed for, as solve_kronecker applies them step by step.
        if (p != col)
            for (int c = col; c < size; ++c) std::swap(lu[p][c], lu[col][c]);
        for (int r = col + 1; r < size; ++r) {
            const Scalar factor = lu[r][col] / lu[col][col];
            for (int c = col + 1; c < size; ++c) lu[r][c] -= factor * lu[col][c];
            lu[r][col] = factor;
        }
    }
}

template <int size, class Scalar>
void solve_kronecker(const Scalar (&lu)[4][4], const int (&pivot)[4], Scalar* y) {
    for (int col = 0; col < size; ++col) {
        if (pivot[col] != col) std::swap(y[pivot[col]], y[col]);
        for (int r = col + 1; r < size; ++r) y[r] -= lu[r][col] * y[col];
    }
    for (int r = size - 1; r >= 0; --r) {
        Scalar value = y[r];
        for (int c = r + 1; c < size; ++c) value -= lu[r][c] * y[c];
        y[r] = value / lu[r][r];
    }
}

// Solves P_kk Y + Y Q_ll' = R in place in rhs (see factor_kronecker).
template <int s, int q, class Matrix, class Rhs>
void solve_small_fixed(const Matrix& P, Eigen::Index k0, const Matrix& Q, Eigen::Index l0, Rhs& rhs) {
    using Scalar = typename Matrix::Scalar;
    constexpr int size = s * q;
    Scalar lu[4][4], y[4];
    int pivot[4];
    factor_kronecker<s, q>(P, k0, Q, l0, lu, pivot);
    for (int b = 0; b < q; ++b)
        for (int a = 0; a < s; ++a) y[b * s + a] = rhs(a, b);
    solve_kronecker<size>(lu, pivot, y);
    for (int b = 0; b < q; ++b)
        for (int a = 0; a < s; ++a) rhs(a, b) = y[b * s + a];
}

template <class Matrix, class Rhs>
void solve_small(const Matrix& P, Eigen::Index k0, Eigen::Index s, const Matrix& Q, Eigen::Index l0, Eigen::Index q,
                 Rhs&& rhs) {
    if (s == 2) {
        if (q == 2)
            solve_small_fixed<2, 2>(P, k0, Q, l0, rhs);
        else
            solve_small_fixed<2, 1>(P, k0, Q, l0, rhs);
    } else if (q == 2) {
        solve_small_fixed<1, 2>(P, k0, Q, l0, rhs);
    } else {
        solve_small_fixed<1, 1>(P, k0, Q, l0, rhs);
    }
}

// sums[b][a] = sum over m = 0 .. count-1 of r[a + 2 m] s_rows[b + m n] (= R(a, from + m)
// S(l0 + b, from + m)), each sum in the order of m from its first term. The entries of one m are
// adjacent in `row` (2 x n, column-major) and in S's two rows: the s x q sums advance side by side,
// unrolled for the block sizes, with the pointers stepping (no indexed stride the compiler would
// version the loop on).
template <int s, int q, class Scalar>
void row_products(const Scalar* __restrict r, const Scalar* __restrict s_rows, Eigen::Index n, Eigen::Index count,
                  Scalar (&sums)[2][2]) {
    Scalar acc[q][s];
    for (int b = 0; b < q; ++b)
        for (int a = 0; a < s; ++a) acc[b][a] = r[a] * s_rows[b];
    const Scalar* const end = r + 2 * count;
    for (r += 2, s_rows += n; r != end; r += 2, s_rows += n)
        for (int b = 0; b < q; ++b)
            for (int a = 0; a < s; ++a) acc[b][a] = acc[b][a] + r[a] * s_rows[b];
    for (int b = 0; b < q; ++b)
        for (int a = 0; a < s; ++a) sums[b][a] = acc[b][a];
}

// row(0..s, l0 .. l0 + q) -= row(0..s, l0 + q ..) S(l0 .. l0 + q, l0 + q ..)' (schur_solvers.hpp),
// here inlined into the solver's loop.
template <class Matrix>
inline void subtract_row_products_inline(Matrix& row, Eigen::Index s, const Matrix& S, Eigen::Index l0,
                                         Eigen::Index q) {
    using Scalar = typename Matrix::Scalar;
    const Eigen::Index n = S.rows(), from = l0 + q, count = n - from;
    if (count <= 0) return;
    const Scalar* r = row.data() + 2 * from;
    const Scalar* s_rows = S.data() + l0 + from * n;
    Scalar sums[2][2];
    if (s == 2) {
        if (q == 2)
            row_products<2, 2>(r, s_rows, n, count, sums);
        else
            row_products<2, 1>(r, s_rows, n, count, sums);
    } else if (q == 2) {
        row_products<1, 2>(r, s_rows, n, count, sums);
    } else {
        row_products<1, 1>(r, s_rows, n, count, sums);
    }
    for (Eigen::Index b = 0; b < q; ++b)
        for (Eigen::Index a = 0; a < s; ++a) row(a, l0 + b) -= sums[b][a];
}

}  // namespace

template <class Matrix>
void subtract_row_products(Matrix& row, Eigen::Index s, const Matrix& S, Eigen::Index l0, Eigen::Index q) {
    subtract_row_products_inline(row, s, S, l0, q);
}

template void subtract_row_products<Mat>(Mat&, Eigen::Index, const Mat&, Eigen::Index, Eigen::Index);
template void subtract_row_products<LongMat>(LongMat&, Eigen::Index, const LongMat&, Eigen::Index, Eigen::Index);

// Start of each diagonal block (1x1 real eigenvalue or 2x2 complex pair) of an upper
// quasi-triangular S, plus a final entry n.
template <class Matrix>
void quasi_triangular_blocks(const Matrix& S, std::vector<Eigen::Index>& starts) {
    const Eigen::Index n = S.rows();
    starts.clear();
    for (Eigen::Index i = 0; i < n;) {
        starts.push_back(i);
        i += (i + 1 < n && S(i + 1, i) != 0.0) ? 2 : 1;
    }
    starts.push_back(n);
}

// Solves S X + X S' = C in place (C symmetric on entry, the symmetric X on exit) for an upper
// quasi-triangular S: Bartels-Stewart by block rows from the bottom. Block (k, l), l >= k, reads
//   S_kk X_kl + X_kl S_ll' = C_kl - S(k, >k) X(>k, l) - X(k, >l) S(l, >l)',
// which needs only the already-solved trailing block X(>k, >k) and the blocks of row k to the
// right of l. Each S_kk X + X S_ll' = R is a 1x1..4x4 Kronecker system. `row` is scratch.
// Used by h2_squared with one Schur form for both Gramians instead of two SB03MD calls: this
// avoids SB03MD's per-element DLASY2 calls and lets both right-hand sides be transformed as
// thin products U' B, C U (the benchmark in bench/bench_control.cpp shows the difference).
template <class Matrix>
void solve_quasi_triangular_lyapunov(const Matrix& S, const std::vector<Eigen::Index>& starts, Matrix& X, Matrix& row) {
    using Scalar = typename Matrix::Scalar;
    using Small = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic, 0, 2, 2>;
    const Eigen::Index n = S.rows();
    const std::size_t blocks = starts.size() - 1;
    row.resize(2, n);
    for (std::size_t kb = blocks; kb-- > 0;) {
        const Eigen::Index k0 = starts[kb], s = starts[kb + 1] - k0, tail = k0 + s, width = n - tail;
        auto R = row.topRows(s);
        // Right-hand sides of the whole block row, columns right of the diagonal block.
        if (width > 0) {
            R.rightCols(width) = X.block(k0, tail, s, width);
            R.rightCols(width).noalias() -= S.block(k0, tail, s, width) * X.bottomRightCorner(width, width);
        }
        for (std::size_t lb = blocks; lb-- > kb + 1;) {
            const Eigen::Index l0 = starts[lb], q = starts[lb + 1] - l0, right = n - (l0 + q);
            auto block = R.middleCols(l0, q);
            if (right > 0) subtract_row_products_inline(row, s, S, l0, q);
            solve_small(S, k0, s, S, l0, q, block);
        }
        // The diagonal block: C_kk - P - P' with P = S(k, >k) X(>k, k) = S(k, >k) X(k, >k)'.
        // A zeroed 2 x 2 whose leading s x s block is the diagonal block: the unrolled 2 x 2
        // solve reads no storage that GCC cannot prove written.
        Eigen::Matrix<Scalar, 2, 2> diagonal_storage = Eigen::Matrix<Scalar, 2, 2>::Zero();
        auto diagonal = diagonal_storage.topLeftCorner(s, s);
        diagonal = X.block(k0, k0, s, s);
        if (width > 0) {
            const Small P = S.block(k0, tail, s, width).lazyProduct(R.rightCols(width).transpose());
            diagonal -= P + P.transpose();
        }
        solve_small(S, k0, s, S, k0, s, diagonal);  // S_kk Y + Y S_kk' = R
        diagonal = Scalar(0.5) * (diagonal + diagonal.transpose()).eval();
        X.block(k0, k0, s, s) = diagonal;
        if (width > 0) {
            X.block(k0, tail, s, width) = R.rightCols(width);
            X.block(tail, k0, width, s) = R.rightCols(width).transpose();
        }
    }
}

namespace {

// r0[j] -= x0 v[j] (and r1[j] -= x1 v[j]) for j in [from, to): one pass over v for both rows.
void subtract_multiple(double* __restrict r0, double x0, const double* __restrict v, Eigen::Index from,
                       Eigen::Index to) {
    for (Eigen::Index j = from; j < to; ++j) r0[j] -= x0 * v[j];
}
void subtract_multiples(double* __restrict r0, double* __restrict r1, double x0, double x1,
                        const double* __restrict v, Eigen::Index from, Eigen::Index to) {
    for (Eigen::Index j = from; j < to; ++j) {
        const double vj = v[j];
        r0[j] -= x0 * vj;
        r1[j] -= x1 * vj;
    }
}

// The Kronecker system of the block pair (k0, l0) of S, eliminated once (factor_kronecker): the
// same multipliers and pivots as solve_small_fixed's, so the solves give the same bits.
template <int s, int q>
void factor_small_fixed(const Mat& S, Eigen::Index k0, Eigen::Index l0, QuasiTriangularLyapunovSolver::Kronecker& K) {
    K.size = s * q;
    factor_kronecker<s, q>(S, k0, S, l0, K.lu, K.pivot);
}

// Y (s x q, s, q <= 2) from S_kk Y + Y S_ll' = R in place, y = vec R (column-major, s rows).
void solve_factored(const QuasiTriangularLyapunovSolver::Kronecker& K, double* y) {
    switch (K.size) {
        case 4: solve_kronecker<4>(K.lu, K.pivot, y); break;
        case 2: solve_kronecker<2>(K.lu, K.pivot, y); break;
        default: solve_kronecker<1>(K.lu, K.pivot, y); break;
    }
}

}  // namespace

void QuasiTriangularLyapunovSolver::factor(const Mat& S, const std::vector<Eigen::Index>& starts) {
    S_ = &S;
    starts_ = &starts;
    const std::size_t blocks = starts.size() - 1;
    kronecker_.resize(blocks * blocks);
    for (std::size_t kb = 0; kb < blocks; ++kb)
        for (std::size_t lb = kb; lb < blocks; ++lb) {
            const Eigen::Index k0 = starts[kb], s = starts[kb + 1] - k0, l0 = starts[lb], q = starts[lb + 1] - l0;
            Kronecker& K = kronecker_[kb * blocks + lb];
            if (s == 2 && q == 2)
                factor_small_fixed<2, 2>(S, k0, l0, K);
            else if (s == 2)
                factor_small_fixed<2, 1>(S, k0, l0, K);
            else if (q == 2)
                factor_small_fixed<1, 2>(S, k0, l0, K);
            else
                factor_small_fixed<1, 1>(S, k0, l0, K);
        }
}

void QuasiTriangularLyapunovSolver::solve(Mat& X, Mat& work) const {
    const Mat& S = *S_;
    const std::vector<Eigen::Index>& starts = *starts_;
    const Eigen::Index n = S.rows();
    const std::size_t blocks = starts.size() - 1;
    work.resize(n, 2);  // column a: the right-hand sides (then the solution) of row k0 + a
    double* const r[2] = {work.col(0).data(), work.col(1).data()};
    for (std::size_t kb = blocks; kb-- > 0;) {
        const Eigen::Index k0 = starts[kb], s = starts[kb + 1] - k0, tail = k0 + s;
        // C(k, >k) - S(k, >k) X(>k, >k), by columns i of the solved trailing block X(>k, >k).
        for (Eigen::Index a = 0; a < s; ++a) {
            const double* c = X.col(k0 + a).data();  // C is symmetric: C(k0 + a, j) = C(j, k0 + a)
            for (Eigen::Index j = tail; j < n; ++j) r[a][j] = c[j];
        }
        for (Eigen::Index i = tail; i < n; ++i) {
            if (s == 2)
                subtract_multiples(r[0], r[1], S(k0, i), S(k0 + 1, i), X.col(i).data(), tail, n);
            else
                subtract_multiple(r[0], S(k0, i), X.col(i).data(), tail, n);
        }
        for (std::size_t lb = blocks; lb-- > kb + 1;) {
            const Eigen::Index l0 = starts[lb], q = starts[lb + 1] - l0;
            double y[4];
            for (Eigen::Index b = 0; b < q; ++b)
                for (Eigen::Index a = 0; a < s; ++a) y[b * s + a] = r[a][l0 + b];
            solve_factored(kronecker_[kb * blocks + lb], y);  // S_kk X_kl + X_kl S_ll' = R_kl
            for (Eigen::Index b = 0; b < q; ++b) {
                for (Eigen::Index a = 0; a < s; ++a) r[a][l0 + b] = y[b * s + a];
                // along column l0 + b of S: S(c, l0 + b), c < l0
                if (s == 2)
                    subtract_multiples(r[0], r[1], y[b * s], y[b * s + 1], S.col(l0 + b).data(), tail, l0);
                else
                    subtract_multiple(r[0], y[b], S.col(l0 + b).data(), tail, l0);
            }
        }
        // The diagonal block: C_kk - P - P' with P = S(k, >k) X(>k, k), X(>k, k) = X(k, >k)'.
        double P[2][2] = {}, y[4];
        for (Eigen::Index a = 0; a < s; ++a)
            for (Eigen::Index b = 0; b < s; ++b) {
                double sum = 0.0;
                for (Eigen::Index j = tail; j < n; ++j) sum += S(k0 + a, j) * r[b][j];
                P[a][b] = sum;
            }
        for (Eigen::Index b = 0; b < s; ++b)
            for (Eigen::Index a = 0; a < s; ++a) y[b * s + a] = X(k0 + a, k0 + b) - (P[a][b] + P[b][a]);
        solve_factored(kronecker_[kb * blocks + kb], y);  // S_kk Y + Y S_kk' = R
        for (Eigen::Index a = 0; a < s; ++a)
            for (Eigen::Index b = 0; b < s; ++b) X(k0 + a, k0 + b) = 0.5 * (y[b * s + a] + y[a * s + b]);
        for (Eigen::Index a = 0; a < s; ++a) {
            double* column = X.col(k0 + a).data();
            for (Eigen::Index j = tail; j < n; ++j) {
                column[j] = r[a][j];
                X(k0 + a, j) = r[a][j];
            }
        }
    }
}

template void quasi_triangular_blocks<Mat>(const Mat&, std::vector<Eigen::Index>&);
template void quasi_triangular_blocks<LongMat>(const LongMat&, std::vector<Eigen::Index>&);
template void solve_quasi_triangular_lyapunov<Mat>(const Mat&, const std::vector<Eigen::Index>&, Mat&, Mat&);
template void solve_quasi_triangular_lyapunov<LongMat>(const LongMat&, const std::vector<Eigen::Index>&, LongMat&,
                                                       LongMat&);

// P X + X Q' = C by block rows from the bottom. Block (k, l) reads
//   P_kk X_kl + X_kl Q_ll' = C_kl - P(k, >k) X(>k, l) - X(k, >l) Q(l, >l)',
// which needs the already-solved block rows below k and the blocks of row k right of l.
void solve_quasi_triangular_sylvester(const Mat& P, const std::vector<Eigen::Index>& p_starts, const Mat& Q,
                                      const std::vector<Eigen::Index>& q_starts, Mat& X, Mat& row) {
    const Eigen::Index m = P.rows(), n = Q.rows();
    row.resize(2, n);
    for (std::size_t kb = p_starts.size() - 1; kb-- > 0;) {
        const Eigen::Index k0 = p_starts[kb], s = p_starts[kb + 1] - k0, below = m - (k0 + s);
        auto R = row.topRows(s);
        R = X.middleRows(k0, s);
        if (below > 0) R.noalias() -= P.block(k0, k0 + s, s, below) * X.bottomRows(below);
        for (std::size_t lb = q_starts.size() - 1; lb-- > 0;) {
            const Eigen::Index l0 = q_starts[lb], q = q_starts[lb + 1] - l0, right = n - (l0 + q);
            auto block = R.middleCols(l0, q);
            if (right > 0) block -= R.rightCols(right).lazyProduct(Q.block(l0, l0 + q, q, right).transpose());
            solve_small(P, k0, s, Q, l0, q, block);
        }
        X.middleRows(k0, s) = R;
    }
}

bool lapack_quasi_triangular_sylvester(const Mat& P, const Mat& Q, bool transposed, Mat& X, Mat& backup) {
    const int m = static_cast<int>(P.rows()), n = static_cast<int>(Q.rows()), isgn = 1;
    if (m == 0 || n == 0) return true;
    const char op_p = transposed ? 'T' : 'N', op_q = transposed ? 'N' : 'T';
    thread_local std::vector<int> iwork;
    thread_local std::vector<double> swork;
    int info = 0, liwork = -1, ldswork = -1, iwork_query = 0;
    double scale = 1.0, swork_query[2] = {0.0, 0.0};
    dtrsyl3_(&op_p, &op_q, &isgn, &m, &n, P.data(), &m, Q.data(), &n, X.data(), &m, &scale, &iwork_query, &liwork,
             swork_query, &ldswork, &info, 1, 1);
    liwork = std::max(1, iwork_query);
    ldswork = std::max(2, static_cast<int>(swork_query[0]));
    const std::size_t swork_size = static_cast<std::size_t>(ldswork) * std::max<std::size_t>(2, swork_query[1]);
    if (iwork.size() < static_cast<std::size_t>(liwork)) iwork.resize(static_cast<std::size_t>(liwork));
    if (swork.size() < swork_size) swork.resize(swork_size);
    backup = X;
    dtrsyl3_(&op_p, &op_q, &isgn, &m, &n, P.data(), &m, Q.data(), &n, X.data(), &m, &scale, iwork.data(), &liwork,
             swork.data(), &ldswork, &info, 1, 1);
    if (info < 0) throw Error(fmt::format("flexloc::control: DTRSYL3 rejected argument {}", -info));
    if (info > 0) {
        X = backup;
        return false;
    }
    if (scale != 1.0) X /= scale;
    return true;
}

void solve_sylvester(const SchurFactor& p, const SchurFactor& q, Mat& X, bool transposed, Mat& row, Mat& scratch) {
    if (std::min(p.schur.rows(), q.schur.rows()) >= SchurFactor::lapack_sylvester_from &&
        lapack_quasi_triangular_sylvester(p.schur, q.schur, transposed, X, scratch))
        return;
    if (!transposed) {
        solve_quasi_triangular_sylvester(p.schur, p.blocks, q.schur, q.blocks, X, row);
        return;
    }
    // P' X + X Q = C is P~ Z + Z Q~' = rev(C), X = rev(Z), on the reversed forms (see factor()).
    scratch = X.reverse();
    solve_quasi_triangular_sylvester(p.reversed_schur, p.reversed_blocks, q.reversed_schur, q.reversed_blocks, scratch,
                                     row);
    X = scratch.reverse();
}

void SchurFactor::factor(const Mat& A, const char* function) {
    const Eigen::Index n = A.rows();
    bool converged = true;
    if (n >= lapack_schur_from) {
        // LAPACK's blocked Hessenberg reduction and multishift QR with aggressive early deflation
        // (DHSEQR switches to them from n = 75) beat Eigen's unblocked double-shift QR there.
        const int size = static_cast<int>(n), ld = size;
        schur = A;
        vectors.resize(n, n);
        wr.resize(n);
        wi.resize(n);
        int sdim = 0, info = 0, query = -1;
        double optimal = 0.0;
        dgees_("V", "N", nullptr, &size, schur.data(), &ld, &sdim, wr.data(), wi.data(), vectors.data(), &ld, &optimal,
               &query, nullptr, &info, 1, 1);
        const int lwork = std::max(3 * size, static_cast<int>(optimal));
        if (static_cast<int>(lapack_work.size()) < lwork) lapack_work.resize(static_cast<std::size_t>(lwork));
        dgees_("V", "N", nullptr, &size, schur.data(), &ld, &sdim, wr.data(), wi.data(), vectors.data(), &ld,
               lapack_work.data(), &lwork, nullptr, &info, 1, 1);
        converged = info == 0;
    } else {
        schur = A;
        converged = small_real_schur(schur, vectors, small_schur_work);
    }
    if (!converged)
        throw NumericalError("lyapunov_schur_failed",
                             fmt::format("flexloc::control::{}: {}; no real Schur form of A", function,
                                         A.allFinite() ? "the QR algorithm did not converge"
                                                       : "A has a NaN or infinite entry"));
    // Only the quasi-triangle is meaningful; make the rest exactly zero for the solver.
    for (Eigen::Index j = 0; j < n; ++j)
        for (Eigen::Index i = j + 2; i < n; ++i) schur(i, j) = 0.0;
    quasi_triangular_blocks(schur, blocks);
    quasi_triangular_eigenvalues(schur, blocks, wr, wi);
    // S' X + X S = C is S~ Z + Z S~' = P C P with S~ = P S' P (P the reversal), again upper
    // quasi-triangular: one solver serves both kinds of equation.
    reversed_schur = schur.transpose().reverse();
    quasi_triangular_blocks(reversed_schur, reversed_blocks);
}

template <class Matrix, class Vector>
void quasi_triangular_eigenvalues(const Matrix& S, const std::vector<Eigen::Index>& starts, Vector& wr, Vector& wi) {
    using Scalar = typename Matrix::Scalar;
    const Eigen::Index n = S.rows();
    wr.resize(n);
    wi.resize(n);
    for (std::size_t b = 0; b + 1 < starts.size(); ++b) {
        const Eigen::Index i = starts[b];
        if (starts[b + 1] - i == 1) {
            wr[i] = S(i, i);
            wi[i] = Scalar(0);
            continue;
        }
        if (S(i, i) == S(i + 1, i + 1) && std::signbit(S(i, i + 1)) != std::signbit(S(i + 1, i))) {
            // Standard form (DLANV2, small_real_schur): lambda = p +- i sqrt(|q|) sqrt(|r|), which
            // neither under- nor overflows where q r would.
            wr[i] = wr[i + 1] = S(i, i);
            wi[i] = std::sqrt(std::abs(S(i, i + 1))) * std::sqrt(std::abs(S(i + 1, i)));
            wi[i + 1] = -wi[i];
            continue;
        }
        // [p q; r t]: lambda = (p + t)/2 +- sqrt(((p - t)/2)^2 + q r).
        const Scalar mean = Scalar(0.5) * (S(i, i) + S(i + 1, i + 1));
        const Scalar half_difference = Scalar(0.5) * (S(i, i) - S(i + 1, i + 1));
        const Scalar discriminant = half_difference * half_difference + S(i, i + 1) * S(i + 1, i);
        if (discriminant >= Scalar(0)) {
            wr[i] = mean + std::sqrt(discriminant);
            wr[i + 1] = mean - std::sqrt(discriminant);
            wi[i] = wi[i + 1] = Scalar(0);
        } else {
            wr[i] = wr[i + 1] = mean;
            wi[i] = std::sqrt(-discriminant);
            wi[i + 1] = -wi[i];
        }
    }
}

template void quasi_triangular_eigenvalues<Mat, Vec>(const Mat&, const std::vector<Eigen::Index>&, Vec&, Vec&);
template void quasi_triangular_eigenvalues<LongMat, Eigen::Matrix<long double, Eigen::Dynamic, 1>>(
    const LongMat&, const std::vector<Eigen::Index>&, Eigen::Matrix<long double, Eigen::Dynamic, 1>&,
    Eigen::Matrix<long double, Eigen::Dynamic, 1>&);

void SchurFactor::solve_lyapunov(Mat& Y, bool transposed, Mat& row) const {
    if (transposed) {
        Y.reverseInPlace();  // no temporary: this runs on every Gramian solve
        solve_quasi_triangular_lyapunov(reversed_schur, reversed_blocks, Y, row);
        Y.reverseInPlace();
    } else {
        solve_quasi_triangular_lyapunov(schur, blocks, Y, row);
    }
}

double SchurFactor::spectral_abscissa() const {
    double largest = -std::numeric_limits<double>::infinity();
    for (Eigen::Index i = 0; i < wr.size(); ++i) largest = std::max(largest, wr[i]);
    return largest;
}

namespace {

// DGEES's SELECT for the stable half: Re(lambda) < 0.
int open_left_half_plane(const double* real_part, const double*) { return *real_part < 0.0 ? 1 : 0; }

// The sorted real Schur form of DGEES (SORT = 'S'): Hessenberg QR, then DTRSEN moves the
// Re < 0 eigenvalues first. On return wr, wi hold the eigenvalues in their new order.
bool lapack_sorted_schur(Mat& schur, Mat& vectors, Vec& wr, Vec& wi) {
    const Eigen::Index order = schur.rows();
    const int size = static_cast<int>(order), ld = std::max(1, size);
    std::vector<int> bwork(static_cast<std::size_t>(order));
    int sdim = 0, info = 0, query = -1;
    double optimal = 0.0;
    dgees_("V", "S", open_left_half_plane, &size, schur.data(), &ld, &sdim, wr.data(), wi.data(), vectors.data(), &ld,
           &optimal, &query, bwork.data(), &info, 1, 1);
    const int lwork = std::max(3 * size, static_cast<int>(optimal));
    std::vector<double> work(static_cast<std::size_t>(lwork));
    dgees_("V", "S", open_left_half_plane, &size, schur.data(), &ld, &sdim, wr.data(), wi.data(), vectors.data(), &ld,
           work.data(), &lwork, bwork.data(), &info, 1, 1);
    // INFO = N + 2 (roundoff moved an eigenvalue across in the reordering) is caught by the
    // caller's ordering check; N + 1 (a swap DTRSEN refused) and convergence failures here.
    return info == 0 || info == size + 2;
}

// The same from small_real_schur (about 0.6x the instructions of DGEES's QR below
// SchurFactor::lapack_schur_from) and DGEES's own reordering, DTRSEN on its Schur form.
bool small_sorted_schur(Mat& schur, Mat& vectors, Vec& wr, Vec& wi) {
    thread_local SmallSchurWork small_schur_work;
    thread_local std::vector<Eigen::Index> blocks;
    if (!small_real_schur(schur, vectors, small_schur_work)) return false;
    quasi_triangular_blocks(schur, blocks);
    quasi_triangular_eigenvalues(schur, blocks, wr, wi);
    const Eigen::Index order = schur.rows();
    const int size = static_cast<int>(order), ld = std::max(1, size);
    std::vector<int> select(static_cast<std::size_t>(order));
    for (Eigen::Index i = 0; i < order; ++i) select[static_cast<std::size_t>(i)] = open_left_half_plane(&wr[i], &wi[i]);
    const int lwork = std::max(1, size), liwork = 1;
    std::vector<double> work(static_cast<std::size_t>(lwork));
    int selected = 0, iwork = 0, info = 0;
    double condition = 0.0, separation = 0.0;
    dtrsen_("N", "V", select.data(), &size, schur.data(), &ld, vectors.data(), &ld, wr.data(), wi.data(), &selected,
            &condition, &separation, work.data(), &lwork, &iwork, &liwork, &info, 1, 1);
    return info == 0;
}

}  // namespace

bool balanced_stable_subspace(const Mat& H, Eigen::Index dimension, Mat& U, double& abscissa, double& balanced_norm,
                              StableSchurMethod method) {
    const Eigen::Index order = H.rows();
    Mat schur = H;
    const Vec d = balance_diagonally(schur);
    balanced_norm = schur.norm();
    Mat vectors(order, order);
    Vec wr(order), wi(order);
    const bool small = method == StableSchurMethod::small_qr_and_dtrsen ||
                       (method == StableSchurMethod::automatic && order < SchurFactor::lapack_schur_from);
    if (!(small ? small_sorted_schur(schur, vectors, wr, wi) : lapack_sorted_schur(schur, vectors, wr, wi)))
        return false;
    // DGEES's acceptance: exactly `dimension` eigenvalues Re < 0 after the reordering, all of them
    // leading (roundoff in the swaps may move one across: no clean split, DGEES's INFO = N + 2).
    for (Eigen::Index i = 0; i < order; ++i)
        if ((wr[i] < 0.0) != (i < dimension)) return false;
    abscissa = wr.head(dimension).maxCoeff();
    U = d.asDiagonal() * vectors.leftCols(dimension);  // H = D Hb D^-1: Hb's subspace Z is D Z of H
    return true;
}

}  // namespace flexloc::control::detail
