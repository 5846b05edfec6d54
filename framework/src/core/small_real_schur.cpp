// A real Schur form for small dense matrices (small_real_schur.hpp).
//
// Why not Eigen's RealSchur: at 21 to 74 states its Francis step applies every 3-element reflector
// through the generic applyHouseholderOnTheLeft/Right (a Map, a temporary and a tiny GEMV per
// call); that overhead, not the arithmetic, was most of SchurFactor::factor's time (callgrind on
// beam_6_1_coprime_improved: applyHouseholderOnTheRight<2> alone 18.8 % of the evaluation). Here
// the reflectors are applied inline: on the right along contiguous columns (vectorizable over the
// rows), on the left row-wise, and to the Schur vectors. The algorithm is LAPACK DLAHQR's (small
// bulge, one double shift per sweep), not reference DLAHQR itself, which was no faster
// (docs/performance.md, "Issue 13, session 10").
#include "core/small_real_schur.hpp"

#include <algorithm>
#include <cfloat>
#include <cmath>

namespace flexloc::control::detail {

namespace {

using Index = Eigen::Index;

constexpr double ulp = DBL_EPSILON;       // LAPACK DLAMCH('P'): the relative spacing of doubles
constexpr double safe_minimum = DBL_MIN;  // DLAMCH('S')
// Sums of squares inside these bounds are computed plainly; outside, with scaling.
constexpr double small_squares = 1e-290, large_squares = 1e290;

double scaled_norm(const double* x, Index count) {
    double scale = 0.0;
    for (Index i = 0; i < count; ++i) scale = std::max(scale, std::abs(x[i]));
    if (scale == 0.0) return 0.0;
    double squares = 0.0;
    for (Index i = 0; i < count; ++i) squares += (x[i] / scale) * (x[i] / scale);
    return scale * std::sqrt(squares);
}

// sqrt(a^2 + b^2) without overflow or harmful underflow (LAPACK DLAPY2).
double norm2(double a, double b) {
    const double squares = a * a + b * b;
    if (squares > small_squares && squares < large_squares) return std::sqrt(squares);
    return std::hypot(a, b);
}

// The reflector I - tau [1; v][1; v]' that maps [alpha; x] to [beta; 0] (LAPACK DLARFG): on return
// alpha = beta and x = v. tau = 0 (the identity, x unchanged) when x = 0.
double householder(double& alpha, double* x, Index count) {
    double squares = 0.0;
    for (Index i = 0; i < count; ++i) squares += x[i] * x[i];
    double x_norm = squares > small_squares && squares < large_squares ? std::sqrt(squares) : scaled_norm(x, count);
    if (x_norm == 0.0) return 0.0;
    double beta = -std::copysign(norm2(alpha, x_norm), alpha);
    // |beta| below safe_minimum / eps: scale up so that 1 / (alpha - beta) does not overflow.
    constexpr double tiny = safe_minimum / (0.5 * ulp), inverse_tiny = 1.0 / tiny;
    int rescalings = 0;
    if (std::abs(beta) < tiny) {
        do {
            ++rescalings;
            for (Index i = 0; i < count; ++i) x[i] *= inverse_tiny;
            beta *= inverse_tiny;
            alpha *= inverse_tiny;
        } while (std::abs(beta) < tiny && rescalings < 20);
        x_norm = scaled_norm(x, count);
        beta = -std::copysign(norm2(alpha, x_norm), alpha);
    }
    const double tau = (beta - alpha) / beta, scale = 1.0 / (alpha - beta);
    for (Index i = 0; i < count; ++i) x[i] *= scale;
    for (int r = 0; r < rescalings; ++r) beta *= tiny;
    alpha = beta;
    return tau;
}

// The Schur factorization [a b; c d] = [cs -sn; sn cs] [a' b'; c' d'] [cs sn; -sn cs] of a real
// 2x2 block in standard form (LAPACK DLANV2): c' = 0 for real eigenvalues, else a' = d' and
// b' c' < 0. In place; cs, sn returned.
void standardize_2x2(double& a, double& b, double& c, double& d, double& cs, double& sn) {
    constexpr double multiple = 4.0;
    // DLAMCH('B')^int(log(safe_minimum / eps) / log(2) / 2) = 2^-485 and its inverse.
    static const double safe_small = std::ldexp(1.0, static_cast<int>(std::log2(safe_minimum / ulp) / 2.0));
    static const double safe_large = 1.0 / safe_small;
    cs = 1.0;
    sn = 0.0;
    if (c == 0.0) return;
    if (b == 0.0) {  // swap rows and columns
        cs = 0.0;
        sn = 1.0;
        std::swap(a, d);
        b = -c;
        c = 0.0;
        return;
    }
    if (a - d == 0.0 && std::signbit(b) != std::signbit(c)) return;  // already standard
    double difference = a - d, p = 0.5 * difference;
    const double bc_max = std::max(std::abs(b), std::abs(c));
    const double bc_min_signed = std::min(std::abs(b), std::abs(c)) * std::copysign(1.0, b) * std::copysign(1.0, c);
    double scale = std::max(std::abs(p), bc_max);
    double z = (p / scale) * p + (bc_max / scale) * bc_min_signed;
    if (z >= multiple * ulp) {
        // Real eigenvalues: a and d, then b and the rotation.
        z = p + std::copysign(std::sqrt(scale) * std::sqrt(z), p);
        a = d + z;
        d -= (bc_max / z) * bc_min_signed;
        const double tau = norm2(c, z);
        cs = z / tau;
        sn = c / tau;
        b -= c;
        c = 0.0;
        return;
    }
    // Complex or (almost) equal real eigenvalues: make the diagonal entries equal.
    double sigma = b + c;
    for (int count = 0; count < 20; ++count) {
        scale = std::max(std::abs(difference), std::abs(sigma));
        if (scale >= safe_large) {
            sigma *= safe_small;
            difference *= safe_small;
        } else if (scale <= safe_small) {
            sigma *= safe_large;
            difference *= safe_large;
        } else {
            break;
        }
    }
    p = 0.5 * difference;
    double tau = norm2(sigma, difference);
    cs = std::sqrt(0.5 * (1.0 + std::abs(sigma) / tau));
    sn = -(p / (tau * cs)) * std::copysign(1.0, sigma);
    // [aa bb; cc dd] = [a b; c d] [cs -sn; sn cs], then [a b; c d] = [cs sn; -sn cs] [aa bb; cc dd].
    const double aa = a * cs + b * sn, bb = -a * sn + b * cs, cc = c * cs + d * sn, dd = -c * sn + d * cs;
    a = aa * cs + cc * sn;
    b = bb * cs + dd * sn;
    c = -aa * sn + cc * cs;
    d = -bb * sn + dd * cs;
    const double mean = 0.5 * (a + d);
    a = d = mean;
    if (c == 0.0) return;
    if (b == 0.0) {
        b = -c;
        c = 0.0;
        const double previous_cs = cs;
        cs = -sn;
        sn = previous_cs;
        return;
    }
    if (std::signbit(b) == std::signbit(c)) {
        // Real eigenvalues after all: reduce to upper triangular form.
        const double sab = std::sqrt(std::abs(b)), sac = std::sqrt(std::abs(c));
        p = std::copysign(sab * sac, c);
        tau = 1.0 / std::sqrt(std::abs(b + c));
        a = mean + p;
        d = mean - p;
        b -= c;
        c = 0.0;
        const double cs1 = sab * tau, sn1 = sac * tau;
        const double rotated_cs = cs * cs1 - sn * sn1;
        sn = cs * sn1 + sn * cs1;
        cs = rotated_cs;
    }
}

// x <- cs x + sn y, y <- cs y - sn x over `count` entries `stride` apart (BLAS DROT).
void rotate(double* x, double* y, Index count, Index stride, double cs, double sn) {
    for (Index j = 0; j < count; ++j) {
        const double xj = x[j * stride], yj = y[j * stride];
        x[j * stride] = cs * xj + sn * yj;
        y[j * stride] = cs * yj - sn * xj;
    }
}

// Columns c0, c1, c2 (`count` contiguous rows) times the reflector I - t1 [1 v2 v3]' [1 v2 v3]
// with t2 = t1 v2, t3 = t1 v3, from the right: contiguous, so the compiler vectorizes over rows.
void reflect_columns3(double* __restrict c0, double* __restrict c1, double* __restrict c2, Index count, double v2,
                      double v3, double t1, double t2, double t3) {
    for (Index j = 0; j < count; ++j) {
        const double sum = c0[j] + v2 * c1[j] + v3 * c2[j];
        c0[j] -= sum * t1;
        c1[j] -= sum * t2;
        c2[j] -= sum * t3;
    }
}

void reflect_columns2(double* __restrict c0, double* __restrict c1, Index count, double v2, double t1, double t2) {
    for (Index j = 0; j < count; ++j) {
        const double sum = c0[j] + v2 * c1[j];
        c0[j] -= sum * t1;
        c1[j] -= sum * t2;
    }
}

// block <- (I - tau v v') block; `row` is scratch of at least block.cols() entries.
template <class Block, class Vector>
void reflect_from_left(Block&& block, const Vector& v, double tau, Vec& row) {
    auto r = row.head(block.cols());
    r.noalias() = block.transpose() * v;
    r *= tau;
    block.noalias() -= v * r.transpose();
}

// H = Q' A Q upper Hessenberg by Householder reflectors (LAPACK DGEHD2), U = Q (formed backward,
// as DORGHR does: each reflector then acts on the trailing block only).
void reduce_to_hessenberg(Mat& H, Mat& U, SmallSchurWork& work) {
    const Index n = H.rows();
    work.hessenberg_tau.setZero(n);
    work.row.resize(n);
    work.column.resize(n);
    for (Index k = 0; k + 2 < n; ++k) {
        const Index m = n - k - 1;  // the reflector acts on rows and columns k + 1 ..
        double beta = H(k + 1, k);
        const double tau = householder(beta, &H(k + 2, k), m - 1);
        work.hessenberg_tau[k] = tau;
        if (tau != 0.0) {
            H(k + 1, k) = 1.0;  // v = H(k + 1.., k) while it is applied
            const auto v = H.col(k).segment(k + 1, m);
            auto right = H.rightCols(m);
            auto w = work.column.head(n);
            w.noalias() = right * v;
            w *= tau;
            right.noalias() -= w * v.transpose();
            reflect_from_left(H.bottomRightCorner(m, m), v, tau, work.row);
        }
        H(k + 1, k) = beta;
    }
    U.setIdentity(n, n);
    for (Index k = n - 3; k >= 0; --k) {
        const double tau = work.hessenberg_tau[k];
        if (tau == 0.0) continue;
        const Index m = n - k - 1;
        const double beta = H(k + 1, k);
        H(k + 1, k) = 1.0;
        const auto v = H.col(k).segment(k + 1, m);
        reflect_from_left(U.bottomRightCorner(m, m), v, tau, work.row);
        H(k + 1, k) = beta;
    }
    for (Index j = 0; j + 2 < n; ++j) H.col(j).tail(n - j - 2).setZero();
}

// The implicit double-shift QR on the upper Hessenberg H with the transformations accumulated
// into Z (LAPACK DLAHQR with WANTT = WANTZ = true; Golub-Van Loan Alg. 7.5.2 with its deflation
// and shift strategy). Returns false when a deflation took more than `iteration_cap` iterations.
bool francis_qr(Mat& H, Mat& Z, Index iteration_cap) {
    const Index n = H.rows(), ld = n;
    double* const h = H.data();
    double* const z = Z.data();
    const auto at = [h, ld](Index row, Index col) -> double& { return h[row + col * ld]; };
    const double small_number = safe_minimum * (static_cast<double>(n) / ulp);
    // Exceptional shifts after every 10 iterations without a deflation (DLAHQR's KEXSH, DAT1, DAT2).
    constexpr Index exceptional_every = 10;
    constexpr double exceptional_1 = 0.75, exceptional_2 = -0.4375;
    Index without_deflation = 0;
    for (Index i = n - 1; i >= 0;) {
        // The active block is rows and columns l .. i.
        Index l = 0;
        bool deflated = false;
        for (Index iteration = 0; iteration <= iteration_cap; ++iteration) {
            // A negligible subdiagonal entry H(k, k - 1): the conservative small-subdiagonal test
            // of Ahues and Tisseur (LAWN 122), which keeps eigenvalues of graded matrices accurate.
            Index k = i;
            for (; k > l; --k) {
                const double sub = std::abs(at(k, k - 1));
                if (sub <= small_number) break;
                double nearby = std::abs(at(k - 1, k - 1)) + std::abs(at(k, k));
                if (nearby == 0.0) {
                    if (k - 2 >= 0) nearby += std::abs(at(k - 1, k - 2));
                    if (k + 1 <= n - 1) nearby += std::abs(at(k + 1, k));
                }
                if (sub <= ulp * nearby) {
                    const double super = std::abs(at(k - 1, k));
                    const double ab = std::max(sub, super), ba = std::min(sub, super);
                    const double gap = std::abs(at(k - 1, k - 1) - at(k, k)), diagonal = std::abs(at(k, k));
                    const double aa = std::max(diagonal, gap), bb = std::min(diagonal, gap), s = aa + ab;
                    if (ba * (ab / s) <= std::max(small_number, ulp * (bb * (aa / s)))) break;
                }
            }
            l = k;
            if (l > 0) at(l, l - 1) = 0.0;
            if (l >= i - 1) {  // a 1x1 or 2x2 block split off
                deflated = true;
                break;
            }
            ++without_deflation;
            // The shifts: the eigenvalues of the trailing 2x2 block, or exceptional ones.
            double h11, h12, h21, h22;
            if (without_deflation % (2 * exceptional_every) == 0) {
                const double s = std::abs(at(i, i - 1)) + std::abs(at(i - 1, i - 2));
                h11 = exceptional_1 * s + at(i, i);
                h12 = exceptional_2 * s;
                h21 = s;
                h22 = h11;
            } else if (without_deflation % exceptional_every == 0) {
                const double s = std::abs(at(l + 1, l)) + std::abs(at(l + 2, l + 1));
                h11 = exceptional_1 * s + at(l, l);
                h12 = exceptional_2 * s;
                h21 = s;
                h22 = h11;
            } else {
                h11 = at(i - 1, i - 1);
                h21 = at(i, i - 1);
                h12 = at(i - 1, i);
                h22 = at(i, i);
            }
            double rt1r = 0.0, rt1i = 0.0, rt2r = 0.0, rt2i = 0.0;
            const double s = std::abs(h11) + std::abs(h12) + std::abs(h21) + std::abs(h22);
            if (s != 0.0) {
                h11 /= s;
                h21 /= s;
                h12 /= s;
                h22 /= s;
                const double trace = 0.5 * (h11 + h22);
                const double det = (h11 - trace) * (h22 - trace) - h12 * h21;
                const double root = std::sqrt(std::abs(det));
                if (det >= 0.0) {  // a complex pair
                    rt1r = rt2r = trace * s;
                    rt1i = root * s;
                    rt2i = -rt1i;
                } else {  // real: both shifts at the one closer to h22
                    rt1r = trace + root;
                    rt2r = trace - root;
                    if (std::abs(rt1r - h22) <= std::abs(rt2r - h22))
                        rt2r = rt1r = rt1r * s;
                    else
                        rt1r = rt2r = rt2r * s;
                }
            }
            // Start the bulge at row m where two consecutive subdiagonal entries are small
            // enough that the first column of (H - s1)(H - s2) leaves H(m, m - 1) negligible.
            double v[3];
            Index m = i - 2;
            for (;; --m) {
                double h21s = at(m + 1, m);
                double scale = std::abs(at(m, m) - rt2r) + std::abs(rt2i) + std::abs(h21s);
                h21s /= scale;
                v[0] = h21s * at(m, m + 1) + (at(m, m) - rt1r) * ((at(m, m) - rt2r) / scale) - rt1i * (rt2i / scale);
                v[1] = h21s * (at(m, m) + at(m + 1, m + 1) - rt1r - rt2r);
                v[2] = h21s * at(m + 2, m + 1);
                scale = std::abs(v[0]) + std::abs(v[1]) + std::abs(v[2]);
                v[0] /= scale;
                v[1] /= scale;
                v[2] /= scale;
                if (m == l) break;
                const double h00 = std::abs(at(m, m - 1)) * (std::abs(v[1]) + std::abs(v[2]));
                const double h01 = std::abs(v[0]) * (std::abs(at(m - 1, m - 1)) + std::abs(at(m, m)) +
                                                     std::abs(at(m + 1, m + 1)));
                if (h00 <= ulp * h01) break;
            }
            // The double-shift sweep: chase the bulge from row m down to i.
            for (k = m; k <= i - 1; ++k) {
                const Index count = std::min<Index>(3, i - k + 1);
                if (k > m) std::copy_n(&at(k, k - 1), count, v);
                const double t1 = householder(v[0], v + 1, count - 1);
                if (k > m) {
                    at(k, k - 1) = v[0];
                    at(k + 1, k - 1) = 0.0;
                    if (k < i - 1) at(k + 2, k - 1) = 0.0;
                } else if (m > l) {
                    // DLAHQR: (1 - t1) H(k, k - 1) instead of -H(k, k - 1), which is wrong when
                    // v[1] and v[2] underflow.
                    at(k, k - 1) *= 1.0 - t1;
                }
                const double v2 = v[1], t2 = t1 * v2;
                if (count == 3) {
                    const double v3 = v[2], t3 = t1 * v3;
                    for (Index j = k; j < n; ++j) {  // rows k .. k + 2 from the left
                        double* const c = h + j * ld + k;
                        const double sum = c[0] + v2 * c[1] + v3 * c[2];
                        c[0] -= sum * t1;
                        c[1] -= sum * t2;
                        c[2] -= sum * t3;
                    }
                    const Index rows = std::min(k + 3, i) + 1;
                    reflect_columns3(h + k * ld, h + (k + 1) * ld, h + (k + 2) * ld, rows, v2, v3, t1, t2, t3);
                    reflect_columns3(z + k * ld, z + (k + 1) * ld, z + (k + 2) * ld, n, v2, v3, t1, t2, t3);
                } else {
                    for (Index j = k; j < n; ++j) {
                        double* const c = h + j * ld + k;
                        const double sum = c[0] + v2 * c[1];
                        c[0] -= sum * t1;
                        c[1] -= sum * t2;
                    }
                    reflect_columns2(h + k * ld, h + (k + 1) * ld, i + 1, v2, t1, t2);
                    reflect_columns2(z + k * ld, z + (k + 1) * ld, n, v2, t1, t2);
                }
            }
        }
        if (!deflated) return false;
        if (l == i - 1) {
            // A 2x2 block: standard form, and its rotation applied to the rest of H and to Z.
            double cs = 1.0, sn = 0.0;
            standardize_2x2(at(i - 1, i - 1), at(i - 1, i), at(i, i - 1), at(i, i), cs, sn);
            if (i + 1 < n) rotate(&at(i - 1, i + 1), &at(i, i + 1), n - i - 1, ld, cs, sn);
            rotate(&at(0, i - 1), &at(0, i), i - 1, 1, cs, sn);
            rotate(z + (i - 1) * ld, z + i * ld, n, 1, cs, sn);
        }
        without_deflation = 0;
        i = l - 1;
    }
    return true;
}

}  // namespace

bool small_real_schur(Mat& A, Mat& U, SmallSchurWork& work, Eigen::Index iteration_cap) {
    const Index n = A.rows();
    if (n == 0) {
        U.resize(0, 0);
        return true;
    }
    // A NaN or infinity is refused up front: a Householder tail of NaNs and zeros has a zero
    // norm under std::max (NaN comparisons are false), so the reduction would zero the NaN away
    // and return the Schur form of another matrix; one in deflated structure would pass as is.
    if (!A.allFinite()) return false;
    reduce_to_hessenberg(A, U, work);
    return francis_qr(A, U, iteration_cap >= 0 ? iteration_cap : 30 * std::max<Index>(10, n));
}

}  // namespace flexloc::control::detail
