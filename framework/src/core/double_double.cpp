// Compiled with -ffp-contract=off (framework/CMakeLists.txt): a compiler-fused a * b + c would
// break the error-free transformations below.
#include "flexloc/double_double.hpp"

#include <cmath>

namespace flexloc::control {

namespace {

// s + e = a + b exactly (Knuth's TwoSum, any order of magnitude).
inline void two_sum(double a, double b, double& s, double& e) {
    s = a + b;
    const double z = s - a;
    e = (a - (s - z)) + (b - z);
}

// hi, lo (rows x cols, column-major) = a (rows x inner) x (inner x cols), Dot2 per entry:
// TwoProduct by FMA, TwoSum into hi, the errors summed in lo. The i loop vectorizes; the "fma"
// clone (FMA, which implies AVX) is picked at load time where the CPU has FMA, the default clone
// calls the C library's fma (exact everywhere, slower). (A clone for "arch=haswell" would be
// picked only on that CPU model, not on AMD or later Intel CPUs.)
__attribute__((target_clones("fma", "default"))) void dot2_product(
    const double* __restrict a, long rows, long inner, const double* __restrict x, long cols, double* __restrict hi,
    double* __restrict lo) {
    for (long j = 0; j < cols; ++j) {
        double* __restrict s = hi + j * rows;
        double* __restrict c = lo + j * rows;
        for (long i = 0; i < rows; ++i) s[i] = c[i] = 0.0;
        for (long k = 0; k < inner; ++k) {
            const double xk = x[k + j * inner];
            if (xk == 0.0) continue;
            const double* __restrict ak = a + k * rows;
            for (long i = 0; i < rows; ++i) {
                const double p = ak[i] * xk;
                const double e = std::fma(ak[i], xk, -p);
                const double t = s[i] + p;
                const double z = t - s[i];
                c[i] += ((s[i] - (t - z)) + (p - z)) + e;
                s[i] = t;
            }
        }
    }
}

}  // namespace

void double_double_product(const Mat& A, const DoubleDoubleMat& X, DoubleDoubleMat& P) {
    const Eigen::Index rows = A.rows(), inner = A.cols(), cols = X.hi.cols();
    P.hi.resize(rows, cols);
    P.lo.resize(rows, cols);
    dot2_product(A.data(), rows, inner, X.hi.data(), cols, P.hi.data(), P.lo.data());
    if (X.lo.size() != 0) P.lo.noalias() += A * X.lo;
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
    // The exact TwoSum errors make every entry independent of the order of its terms, so R is
    // exactly symmetric.
    for (Eigen::Index j = 0; j < n; ++j)
        for (Eigen::Index i = 0; i < n; ++i) {
            double t, e1, u, e2;
            two_sum(P.hi(i, j), P.hi(j, i), t, e1);
            two_sum(t, q ? Q.hi(i, j) : 0.0, u, e2);
            double low = e1 + e2;
            if (p_lo) low += P.lo(i, j) + P.lo(j, i);
            if (q_lo) low += Q.lo(i, j);
            R(i, j) = u + low;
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

}  // namespace flexloc::control
