// Compiled with -ffp-contract=off (framework/CMakeLists.txt): a compiler-fused a * b + c would
// break the error-free transformations below.
#include "flexloc/double_double.hpp"

#include "core/schur_solvers.hpp"
#include "core/sparse_double_double.hpp"

#include <cmath>

namespace flexloc::control {

namespace {

// s + e = a + b exactly (Knuth's TwoSum, any order of magnitude).
inline void two_sum(double a, double b, double& s, double& e) {
    s = a + b;
    const double z = s - a;
    e = (a - (s - z)) + (b - z);
}

// One Dot2 step: s + c += a x, with TwoProduct a x = p + e (FMA) and TwoSum s + p = t + (error);
// the errors go to c. Every entry of a product takes these steps in the order k = 0, 1, ...
inline void dot2_step(double a, double x, double& s, double& c) {
    const double p = a * x;
    const double e = std::fma(a, x, -p);
    double t, err;
    two_sum(s, p, t, err);
    c += err + e;
    s = t;
}

// hi, lo (rows x cols, column-major) = a (rows x inner) x (inner x cols), Dot2 per entry:
// TwoProduct by FMA, TwoSum into hi, the errors summed in lo. Blocks of 8 rows x 2 columns keep
// their 32 sums in vector registers over the whole k loop (the row-at-a-time loop loaded and
// stored them for every k: 18 instructions per 4 entries and k instead of ~14); the leftover
// rows, and column pairs with a zero column, take the same steps one column at a time, skipping
// zero terms as that loop did (adding them changes no bit; testing for them in the blocked loop
// cost it more than it saved). The
// "fma" clone (FMA, which implies AVX) is picked at load time where the CPU has FMA, the default
// clone calls the C library's fma (exact everywhere, slower). (A clone for "arch=haswell" would
// be picked only on that CPU model, not on AMD or later Intel CPUs.)
__attribute__((target_clones("fma", "default"))) void dot2_product(
    const double* __restrict a, long rows, long inner, const double* __restrict x, long cols, double* __restrict hi,
    double* __restrict lo) {
    constexpr long block_rows = 8;
    const auto zero_column = [&](long j) {
        for (long k = 0; k < inner; ++k)
            if (x[k + j * inner] != 0.0) return false;
        return true;
    };
    for (long j = 0; j < cols; j += 2) {
        const bool pair = j + 1 < cols;
        const double* __restrict x0 = x + j * inner;
        const double* __restrict x1 = pair ? x0 + inner : x0;
        // A zero column (a derivative dB nonzero in one column) goes to the zero-skipping loop.
        const long blocked_rows = zero_column(j) || (pair && zero_column(j + 1)) ? 0 : rows - rows % block_rows;
        for (long i0 = 0; i0 < blocked_rows; i0 += block_rows) {
            double s0[block_rows] = {}, c0[block_rows] = {}, s1[block_rows] = {}, c1[block_rows] = {};
            for (long k = 0; k < inner; ++k) {
                const double* __restrict ak = a + k * rows + i0;
                const double xk0 = x0[k], xk1 = x1[k];
                for (long i = 0; i < block_rows; ++i) {
                    dot2_step(ak[i], xk0, s0[i], c0[i]);
                    dot2_step(ak[i], xk1, s1[i], c1[i]);
                }
            }
            for (long i = 0; i < block_rows; ++i) {
                hi[i0 + i + j * rows] = s0[i];
                lo[i0 + i + j * rows] = c0[i];
                if (pair) {
                    hi[i0 + i + (j + 1) * rows] = s1[i];
                    lo[i0 + i + (j + 1) * rows] = c1[i];
                }
            }
        }
        for (long jj = j; jj < j + (pair ? 2 : 1); ++jj) {
            double* __restrict s = hi + jj * rows;
            double* __restrict c = lo + jj * rows;
            for (long i = blocked_rows; i < rows; ++i) s[i] = c[i] = 0.0;
            for (long k = 0; k < inner; ++k) {
                const double xk = x[k + jj * inner];
                if (xk == 0.0) continue;
                const double* __restrict ak = a + k * rows;
                for (long i = blocked_rows; i < rows; ++i) dot2_step(ak[i], xk, s[i], c[i]);
            }
        }
    }
}

// Columns j0 .. j0 + width of row i of hi, lo = M X (dot2_product_sparse_symmetric): `width`
// sums of each kind in vector registers over the row's nonzeros.
template <long width>
inline void dot2_sparse_row_block(const int* __restrict columns, const double* __restrict values, long begin,
                                  long end, const double* __restrict x, long n, long j0, double* __restrict hi,
                                  double* __restrict lo, long i) {
    double s[width] = {}, c[width] = {};
    for (long t = begin; t < end; ++t) {
        const double a = values[t];
        const double* __restrict xk = x + columns[t] * n + j0;  // X(j0.., k) = X(k, j0..)
        for (long j = 0; j < width; ++j) dot2_step(a, xk[j], s[j], c[j]);
    }
    for (long j = 0; j < width; ++j) {  // column i of the transposed product: contiguous
        hi[j0 + j + i * n] = s[j];
        lo[j0 + j + i * n] = c[j];
    }
}

// hi, lo (n x rows, column-major) = (M X)' for a symmetric n x n X, M given by its nonzero entries
// per row (SparseRows): column i is row i of M X, sum_k M(i, k) X(:, k), in blocks of 16, then 8
// and 4 entries (contiguous stores; the row-wise stores of M X took as many instructions as the
// Dot2 steps of a sparse row). Each entry gets the Dot2 steps dot2_step(M(i, k), X(k, j)) of
// dot2_product in the same order of k; the terms with M(i, k) = 0 are left out (they change
// neither sum).
__attribute__((target_clones("fma", "default"))) void dot2_product_sparse_symmetric(
    const int* __restrict starts, const int* __restrict columns, const double* __restrict values, long rows,
    const double* __restrict x, long n, double* __restrict hi, double* __restrict lo) {
    for (long i = 0; i < rows; ++i) {
        const long begin = starts[i], end = starts[i + 1];
        long j0 = 0;
        for (; j0 + 16 <= n; j0 += 16) dot2_sparse_row_block<16>(columns, values, begin, end, x, n, j0, hi, lo, i);
        if (j0 + 8 <= n) {
            dot2_sparse_row_block<8>(columns, values, begin, end, x, n, j0, hi, lo, i);
            j0 += 8;
        }
        if (j0 + 4 <= n) {
            dot2_sparse_row_block<4>(columns, values, begin, end, x, n, j0, hi, lo, i);
            j0 += 4;
        }
        if (j0 == n) continue;
        // The last 1 .. 3 entries by a block of 4 ending at n: the entries it shares with the
        // block before take the same steps again and get the same bits.
        if (n >= 4)
            dot2_sparse_row_block<4>(columns, values, begin, end, x, n, n - 4, hi, lo, i);
        else
            for (; j0 < n; ++j0) dot2_sparse_row_block<1>(columns, values, begin, end, x, n, j0, hi, lo, i);
    }
}

}  // namespace

void double_double_product(const Mat& A, const DoubleDoubleMat& X, DoubleDoubleMat& P) {
    const Eigen::Index rows = A.rows(), inner = A.cols(), cols = X.hi.cols();
    P.hi.resize(rows, cols);
    P.lo.resize(rows, cols);
    dot2_product(A.data(), rows, inner, X.hi.data(), cols, P.hi.data(), P.lo.data());
    if (X.lo.size() != 0) detail::blas_product(A, false, X.lo, false, P.lo, 1.0, 1.0);
}

void double_double_product(const DoubleDoubleMat& A, const DoubleDoubleMat& X, DoubleDoubleMat& P) {
    double_double_product(A.hi, X, P);
    if (A.lo.size() != 0) P.lo.noalias() += A.lo * X.hi;
}

DoubleDoubleMat transposed(const DoubleDoubleMat& X) {
    return {X.hi.transpose(), X.lo.size() != 0 ? Mat(X.lo.transpose()) : Mat()};
}

__attribute__((target_clones("fma", "default"))) void add_to_double_double(DoubleDoubleMat& Y, const DoubleDoubleMat& X,
                                                                            double factor) {
    if (Y.lo.size() == 0) Y.lo = Mat::Zero(Y.hi.rows(), Y.hi.cols());
    const bool x_lo = X.lo.size() != 0;
    for (Eigen::Index k = 0; k < Y.hi.size(); ++k) {
        const double p = factor * X.hi(k), e = std::fma(factor, X.hi(k), -p);
        double s, t;
        two_sum(Y.hi(k), p, s, t);
        const double lo = Y.lo(k) + (t + e + (x_lo ? factor * X.lo(k) : 0.0));
        Y.hi(k) = s + lo;
        Y.lo(k) = lo - (Y.hi(k) - s);
    }
}

void symmetric_residual(const DoubleDoubleMat& P, const DoubleDoubleMat& Q, Mat& R) {
    const Eigen::Index n = P.hi.rows();
    const bool p_lo = P.lo.size() != 0, q_lo = Q.lo.size() != 0, q = Q.hi.size() != 0;
    R.resize(n, n);
    // Entry (i, j) and entry (j, i) take the same operations: TwoSum's exact error does not
    // depend on the order of its operands, P.lo(i, j) + P.lo(j, i) is one commutative sum, and Q
    // is symmetric. So one triangle is formed (Q read in it) and mirrored: R is exactly symmetric,
    // and the same to the bit for P and P' (the Gramian refinement's sparse product gives P').
    const double *p_hi = P.hi.data(), *p_low = p_lo ? P.lo.data() : nullptr, *q_hi = q ? Q.hi.data() : nullptr,
                 *q_low = q_lo ? Q.lo.data() : nullptr;
    double* r = R.data();
    for (Eigen::Index j = 0; j < n; ++j)
        for (Eigen::Index i = j; i < n; ++i) {
            const Eigen::Index ij = i + j * n, ji = j + i * n;
            double t, e1, u, e2;
            two_sum(p_hi[ij], p_hi[ji], t, e1);
            two_sum(t, q_hi ? q_hi[ij] : 0.0, u, e2);
            double low = e1 + e2;
            if (p_low) low += p_low[ij] + p_low[ji];
            if (q_low) low += q_low[ij];
            r[ij] = r[ji] = u + low;
        }
}

void add_to_double_double(DoubleDoubleMat& L, const Mat& E) {
    if (L.lo.size() == 0) L.lo = Mat::Zero(L.hi.rows(), L.hi.cols());
    for (Eigen::Index k = 0; k < L.hi.size(); ++k) {
        double s, e;
        two_sum(L.hi(k), E(k), s, e);
        const double lo = L.lo(k) + e;
        // Renormalize (|lo| << |s|): hi + lo with |lo| <= ulp(hi) / 2.
        L.hi(k) = s + lo;
        L.lo(k) = lo - (L.hi(k) - s);
    }
}

__attribute__((target_clones("fma", "default"))) double double_double_inner(const DoubleDoubleMat& X, const DoubleDoubleMat& Y) {
    double sum = 0.0, error = 0.0;
    for (Eigen::Index k = 0; k < X.hi.size(); ++k) {
        const double p = X.hi(k) * Y.hi(k);
        double t, e;
        two_sum(sum, p, t, e);
        sum = t;
        error += e + std::fma(X.hi(k), Y.hi(k), -p);
        if (X.lo.size() != 0) error += X.lo(k) * Y.hi(k);
        if (Y.lo.size() != 0) error += X.hi(k) * Y.lo(k);
    }
    return sum + error;
}

namespace detail {

double SparseRows::density() const {
    const double entries = static_cast<double>(rows) * static_cast<double>(cols);
    return entries == 0.0 ? 1.0 : static_cast<double>(columns.size()) / entries;
}

void sparse_rows(const Mat& M, SparseRows& out) {
    out.rows = M.rows();
    out.cols = M.cols();
    out.starts.assign(1, 0);
    out.columns.clear();
    out.values.clear();
    for (Eigen::Index i = 0; i < M.rows(); ++i) {
        for (Eigen::Index k = 0; k < M.cols(); ++k)
            if (M(i, k) != 0.0) {
                out.columns.push_back(static_cast<int>(k));
                out.values.push_back(M(i, k));
            }
        out.starts.push_back(static_cast<int>(out.columns.size()));
    }
}

void transposed_double_double_product_symmetric(const SparseRows& M, const DoubleDoubleMat& X, const Mat& dense_M,
                                                DoubleDoubleMat& PT, Mat& scratch) {
    const Eigen::Index n = X.hi.rows();
    PT.hi.resize(n, M.rows);
    PT.lo.resize(n, M.rows);
    dot2_product_sparse_symmetric(M.starts.data(), M.columns.data(), M.values.data(), M.rows, X.hi.data(), n,
                                  PT.hi.data(), PT.lo.data());
    if (X.lo.size() == 0) return;
    // M X.lo by the DGEMM call of double_double_product, added to the lo parts as it adds them.
    blas_product(dense_M, false, X.lo, false, scratch);
    PT.lo += scratch.transpose();
}

}  // namespace detail

}  // namespace flexloc::control
