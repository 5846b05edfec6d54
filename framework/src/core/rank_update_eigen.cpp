// Eigen-decomposition of a rank-m update of a block-diagonal matrix (rank_update_eigen.hpp).
//
// Why not LAPACK: at 201 states (beam_modal, 100 modes) DGEES of each observer block costs 7-11 ms
// and DGEEV without vectors barely less (docs/performance.md, "Issue 13 after session 8"); the
// structure F = A + U V' with A block diagonal and m << n gives every eigenvalue from an m x m
// determinant in O(n m^2) per evaluation, and every eigenvector in O(n m^2) from its eigenvalue.
#include "core/rank_update_eigen.hpp"

#include "core/schur_solvers.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace flexloc::control::detail {

namespace {

constexpr double eps = std::numeric_limits<double>::epsilon();
using Small = RankUpdateEigen::Small;

// The m x m systems (m <= max_rank) by hand: Gaussian elimination with partial pivoting in
// place, no library dispatch (they run once per root and sweep, at n = 21 the generic LU and
// triangular solves cost more than the O(n m^2) sums around them).
template <int MaxSize>
struct SmallLu {
    using Matrix = Eigen::Matrix<Complex, Eigen::Dynamic, Eigen::Dynamic, 0, MaxSize, MaxSize>;
    Matrix lu;
    int pivot[MaxSize] = {};
    Eigen::Index m = 0;
    // `floor` > 0: a pivot below it is replaced by it (inverse iteration on a singular M).
    bool factor(const Matrix& M, double floor = 0.0) {
        lu = M;
        m = M.rows();
        for (Eigen::Index c = 0; c < m; ++c) {
            Eigen::Index p = c;
            for (Eigen::Index r = c + 1; r < m; ++r)
                if (std::norm(lu(r, c)) > std::norm(lu(p, c))) p = r;
            pivot[c] = static_cast<int>(p);
            if (p != c)
                for (Eigen::Index k = 0; k < m; ++k) std::swap(lu(c, k), lu(p, k));
            if (std::abs(lu(c, c)) < floor) lu(c, c) = floor;
            if (lu(c, c) == 0.0) return false;
            const Complex inverse = 1.0 / lu(c, c);
            for (Eigen::Index r = c + 1; r < m; ++r) {
                lu(r, c) *= inverse;
                for (Eigen::Index k = c + 1; k < m; ++k) lu(r, k) -= lu(r, c) * lu(c, k);
            }
        }
        return true;
    }
    // M x = b in place.
    void solve(Complex* b) const {
        for (Eigen::Index c = 0; c < m; ++c) std::swap(b[c], b[pivot[c]]);  // P b (whole rows were swapped)
        for (Eigen::Index c = 0; c < m; ++c)
            for (Eigen::Index r = c + 1; r < m; ++r) b[r] -= lu(r, c) * b[c];
        for (Eigen::Index r = m - 1; r >= 0; --r) {
            for (Eigen::Index k = r + 1; k < m; ++k) b[r] -= lu(r, k) * b[k];
            b[r] /= lu(r, r);
        }
    }
    // M' x = b in place (M = P' L U: U' y = b, L' w = y, x = P' w).
    void solve_transposed(Complex* b) const {
        for (Eigen::Index r = 0; r < m; ++r) {
            for (Eigen::Index k = 0; k < r; ++k) b[r] -= lu(k, r) * b[k];
            b[r] /= lu(r, r);
        }
        for (Eigen::Index r = m - 1; r >= 0; --r) {
            for (Eigen::Index k = r + 1; k < m; ++k) b[r] -= lu(k, r) * b[k];
        }
        for (Eigen::Index c = m - 1; c >= 0; --c) std::swap(b[c], b[pivot[c]]);
    }
};

// sums(r, c) = sum_i basis(i, r) terms(i, c) for r < Rows and every (even number of) column c of
// terms: the secular sums of every root update. Why by hand: Eigen's lazy product of these shapes
// ran scalar, ~27 k instructions per update at 201 states, 29 % of beam_modal's evaluation
// (docs/performance.md, "Issue 13, session 10"). Here two columns of terms at a time against all
// Rows basis columns, even and odd i in the two lanes of an SSE2 register (x86-64's baseline), the
// lanes added at the end; the portable loop below sums in that same order.
template <int Rows>
void secular_sums(const Mat& basis, const Mat& terms, Mat& sums) {
    const Eigen::Index n = basis.rows(), pairs = n / 2;
    for (Eigen::Index c = 0; c + 1 < terms.cols(); c += 2) {
        const double *t0 = terms.col(c).data(), *t1 = terms.col(c + 1).data();
        double even0[Rows], odd0[Rows], even1[Rows], odd1[Rows];
#if defined(__SSE2__)
        __m128d acc0[Rows], acc1[Rows];
        for (int r = 0; r < Rows; ++r) acc0[r] = acc1[r] = _mm_setzero_pd();
        for (Eigen::Index p = 0; p < pairs; ++p) {
            const __m128d a = _mm_loadu_pd(t0 + 2 * p), b = _mm_loadu_pd(t1 + 2 * p);
            for (int r = 0; r < Rows; ++r) {
                const __m128d x = _mm_loadu_pd(basis.col(r).data() + 2 * p);
                acc0[r] = _mm_add_pd(acc0[r], _mm_mul_pd(x, a));
                acc1[r] = _mm_add_pd(acc1[r], _mm_mul_pd(x, b));
            }
        }
        for (int r = 0; r < Rows; ++r) {
            _mm_storel_pd(&even0[r], acc0[r]);
            _mm_storeh_pd(&odd0[r], acc0[r]);
            _mm_storel_pd(&even1[r], acc1[r]);
            _mm_storeh_pd(&odd1[r], acc1[r]);
        }
#else
        for (int r = 0; r < Rows; ++r) even0[r] = odd0[r] = even1[r] = odd1[r] = 0.0;
        for (Eigen::Index p = 0; p < pairs; ++p)
            for (int r = 0; r < Rows; ++r) {
                const double* x = basis.col(r).data() + 2 * p;
                even0[r] += x[0] * t0[2 * p];
                odd0[r] += x[1] * t0[2 * p + 1];
                even1[r] += x[0] * t1[2 * p];
                odd1[r] += x[1] * t1[2 * p + 1];
            }
#endif
        for (int r = 0; r < Rows; ++r) {
            double s0 = even0[r] + odd0[r], s1 = even1[r] + odd1[r];
            if (n % 2 != 0) {
                s0 += basis(n - 1, r) * t0[n - 1];
                s1 += basis(n - 1, r) * t1[n - 1];
            }
            sums(r, c) = s0;
            sums(r, c + 1) = s1;
        }
    }
}

// x = S^-1 y for one block (rows `start`.. of y), in place on the complex rows of `out`.
template <class In, class Out>
void apply_2x2_rows(const Complex (&m)[2][2], const In& y0, const In& y1, Out&& out0, Out&& out1) {
    out0 = m[0][0] * y0 + m[0][1] * y1;
    out1 = m[1][0] * y0 + m[1][1] * y1;
}

}  // namespace

bool RankUpdateEigen::modal_basis(const Mat& A, const std::vector<Eigen::Index>& starts, const Mat& U, const Mat& Vt) {
    const Eigen::Index n = A.rows(), m = U.cols();
    blocks_.clear();
    poles_.resize(n);
    for (std::size_t b = 0; b + 1 < starts.size(); ++b) {
        const Eigen::Index s = starts[b], size = starts[b + 1] - s;
        if (size != 1 && size != 2) return fail("block_size");
        const double a = A(s, s);
        if (size == 1 || (A(s, s + 1) == 0.0 && A(s + 1, s) == 0.0)) {
            // A 1x1 block (or a diagonal 2x2 block, taken as two).
            for (Eigen::Index i = 0; i < size; ++i) {
                Block block;
                block.start = s + i;
                poles_[s + i] = A(s + i, s + i);
                blocks_.push_back(block);
            }
            continue;
        }
        const double bb = A(s, s + 1), c = A(s + 1, s), e = A(s + 1, s + 1);
        const double h = 0.5 * (a + e), g = 0.5 * (a - e), disc = g * g + bb * c;
        Block block;
        block.start = s;
        block.size = 2;
        Complex lambda[2];
        if (disc < 0.0) {
            const double mu = std::sqrt(-disc);
            lambda[0] = {h, mu};
            lambda[1] = {h, -mu};
        } else if (disc > 0.0) {
            // Two real eigenvalues: the larger in magnitude directly, the other from the determinant.
            const double r = std::sqrt(disc), l1 = h + std::copysign(r, h);
            if (l1 == 0.0) return fail("defective_block");
            lambda[0] = l1;
            lambda[1] = (a * e - bb * c) / l1;
        } else {
            return fail("defective_block");
        }
        for (int k = 0; k < 2; ++k) {
            // (B - lambda) v = 0 from whichever row gives the longer vector.
            const Complex v1[2] = {bb, lambda[k] - a}, v2[2] = {lambda[k] - e, c};
            const double n1 = std::hypot(std::abs(v1[0]), std::abs(v1[1])), n2 = std::hypot(std::abs(v2[0]), std::abs(v2[1]));
            const Complex* v = n1 >= n2 ? v1 : v2;
            const double norm = std::max(n1, n2);
            if (!(norm > 0.0)) return fail("defective_block");
            block.s[0][k] = v[0] / norm;
            block.s[1][k] = v[1] / norm;
            poles_[s + k] = lambda[k];
        }
        const Complex det = block.s[0][0] * block.s[1][1] - block.s[0][1] * block.s[1][0];
        // Unit columns: |det| is the sine of their angle; below 1e-8 the block is nearly defective.
        if (!(std::abs(det) > 1e-8)) return fail("defective_block");
        block.s_inv[0][0] = block.s[1][1] / det;
        block.s_inv[0][1] = -block.s[0][1] / det;
        block.s_inv[1][0] = -block.s[1][0] / det;
        block.s_inv[1][1] = block.s[0][0] / det;
        blocks_.push_back(block);
    }
    if (starts.empty() || starts.back() != n) return fail("block_size");
    pole_re_ = poles_.real();
    pole_im_ = poles_.imag();
    // U~ = S^-1 U, V~' = V' S.
    Ut_ = U.cast<Complex>();
    Vt_ = Vt.cast<Complex>();
    for (const Block& block : blocks_) {
        if (block.size == 1) continue;
        const Eigen::Index s = block.start;
        for (Eigen::Index j = 0; j < m; ++j) {
            const Complex u0 = U(s, j), u1 = U(s + 1, j);
            apply_2x2_rows(block.s_inv, u0, u1, Ut_(s, j), Ut_(s + 1, j));
            const Complex v0 = Vt(j, s), v1 = Vt(j, s + 1);
            Vt_(j, s) = v0 * block.s[0][0] + v1 * block.s[1][0];
            Vt_(j, s + 1) = v0 * block.s[0][1] + v1 * block.s[1][1];
        }
    }
    // Balance each modal coordinate, u~_i -> u~_i / s_i, v~_i -> v~_i s_i with s_i = (|u~_i| /
    // |v~_i|)^(1/2), as DGEBAL balances the Schur path's blocks: the observer's gains B_K ~ 1e5 next
    // to C2 ~ 1 (sensor noise 1e-5) otherwise leave the small modes' eigenvectors resolved only
    // relative to ||B_K C2||. A conjugate pair gets one scale (equal norms), so S diag(s) keeps
    // its block structure.
    scale_.setOnes(n);
    for (Eigen::Index i = 0; i < n; ++i) {
        const double u = Ut_.row(i).norm(), v = Vt_.col(i).norm();
        if (u > 0.0 && v > 0.0) scale_[i] = std::sqrt(u / v);
    }
    Ut_ = scale_.cwiseInverse().asDiagonal() * Ut_;
    Vt_ = Vt_ * scale_.asDiagonal();
    return true;
}

bool RankUpdateEigen::resolvent(Complex lambda, bool squares) {
    // (lambda - d_i)^-1 (and its square) in real arithmetic, two entries per SSE2 operation.
    re_ = lambda.real() - pole_re_.array();
    im_ = lambda.imag() - pole_im_.array();
    inv_ = (re_.array().square() + im_.array().square()).inverse();
    if (!inv_.allFinite()) return false;
    basis_.col(0) = re_.cwiseProduct(inv_);
    basis_.col(1) = -im_.cwiseProduct(inv_);
    if (squares) {
        basis_.col(2) = basis_.col(0).array().square() - basis_.col(1).array().square();
        basis_.col(3) = 2.0 * basis_.col(0).cwiseProduct(basis_.col(1));
    }
    return true;
}

void RankUpdateEigen::secular_matrices(bool derivative, Small& M, Small& Mp) {
    // One real product of the resolvent columns with the pole terms V~(a, i) U~(i, b) gives every
    // entry of M = I - V~'(lambda - D)^-1 U~ and M' = V~'(lambda - D)^-2 U~ (n m^2 in all, no
    // complex GEMM overhead per entry).
    const Eigen::Index m = Ut_.cols(), mm = m * m;
    sums_.resize(4, 2 * mm);
    if (derivative)
        secular_sums<4>(basis_, terms_, sums_);
    else
        secular_sums<2>(basis_, terms_, sums_);
    for (Eigen::Index b = 0; b < m; ++b)
        for (Eigen::Index a = 0; a < m; ++a) {
            const Eigen::Index ab = a + b * m;
            M(a, b) = Complex(a == b ? 1.0 : 0.0, 0.0) -
                      Complex(sums_(0, ab) - sums_(1, mm + ab), sums_(0, mm + ab) + sums_(1, ab));
            if (derivative)
                Mp(a, b) = Complex(sums_(2, ab) - sums_(3, mm + ab), sums_(2, mm + ab) + sums_(3, ab));
        }
}

bool RankUpdateEigen::find_roots() {
    const Eigen::Index n = poles_.size(), m = Ut_.cols();
    values_ = poles_;
    re_.resize(n);
    im_.resize(n);
    inv_.resize(n);
    basis_.resize(n, 4);
    terms_.resize(n, 2 * m * m);
    for (Eigen::Index b = 0; b < m; ++b)
        for (Eigen::Index a = 0; a < m; ++a) {
            const CVec term = Vt_.row(a).transpose().cwiseProduct(Ut_.col(b));
            terms_.col(a + b * m) = term.real();
            terms_.col(m * m + a + b * m) = term.imag();
        }
    // Every root free in the complex plane, also those of conjugate pole pairs: a pair the update
    // damps past critical becomes two real roots, and two real poles can merge into a pair, which
    // an iteration kept symmetric (one root per pair, or real roots on the axis) cannot follow.
    // Start each root at its pole moved to first order, d_k + (U~ V~')_kk; a pole the update does
    // not reach (||u~_k|| ||v~_k|| below eps |d_k|) is a root to working precision: deflated.
    std::vector<char> done(static_cast<std::size_t>(n), 0);
    std::vector<double> last(static_cast<std::size_t>(n), std::numeric_limits<double>::infinity());
    for (Eigen::Index k = 0; k < n; ++k) {
        const double coupling = Ut_.row(k).norm() * Vt_.col(k).norm();
        const Complex first_order = Ut_.row(k) * Vt_.col(k);
        if (coupling <= eps * std::abs(poles_[k])) {
            done[static_cast<std::size_t>(k)] = 1;
            continue;
        }
        Complex start = poles_[k] + first_order;
        // Off the pole (the iteration divides by lambda - d_k) and, for a real pole, off the real
        // axis (real data would keep a real start real), alternating sides.
        const double side = k % 2 == 0 ? 1.0 : -1.0;
        if (poles_[k].imag() == 0.0)
            start += Complex(0.0, 0.1 * side * coupling);
        else if (std::abs(first_order) < 0.1 * coupling)
            start += 0.1 * coupling * Complex(std::cos(0.7 + 0.37 * static_cast<double>(k)), std::sin(0.7 + 0.37 * static_cast<double>(k)));
        values_[k] = start;
    }
    Vec value_re = values_.real(), value_im = values_.imag();
    Small M(m, m), Mp(m, m);
    SmallLu<max_rank> lu;
    constexpr int max_sweeps = 200;
    for (sweeps_ = 0; sweeps_ < max_sweeps; ++sweeps_) {
        bool active = false;
        for (Eigen::Index k = 0; k < n; ++k) {
            if (done[static_cast<std::size_t>(k)]) continue;
            active = true;
            const Complex lambda = values_[k];
            if (!resolvent(lambda, true)) {
                // On a pole to the last bit: a root the update does not move (deflated).
                done[static_cast<std::size_t>(k)] = 1;
                continue;
            }
            // f'/f of f = det(lambda - D) det M: sum_i (lambda - d_i)^-1 + trace(M^-1 M').
            const Complex pole_sum(basis_.col(0).sum(), basis_.col(1).sum());
            secular_matrices(true, M, Mp);
            // trace(M^-1 M'), column by column.
            if (!lu.factor(M)) {
                // det M(lambda) = 0 in floating point: lambda is a root to the last bit.
                done[static_cast<std::size_t>(k)] = 1;
                continue;
            }
            Complex trace = 0.0;
            for (Eigen::Index c = 0; c < m; ++c) {
                Complex column[max_rank];
                for (Eigen::Index r = 0; r < m; ++r) column[r] = Mp(r, c);
                lu.solve(column);
                trace += column[c];
            }
            const Complex newton = 1.0 / (pole_sum + trace);
            // Aberth: the other roots' repulsion sum_{i != k} (lambda - lambda_i)^-1.
            re_ = lambda.real() - value_re.array();
            im_ = lambda.imag() - value_im.array();
            re_[k] = 1.0;
            im_[k] = 0.0;
            inv_ = (re_.array().square() + im_.array().square()).inverse();
            const Complex repulsion(re_.dot(inv_) - 1.0, -im_.dot(inv_));
            const Complex correction = newton / (1.0 - newton * repulsion);
            if (!std::isfinite(correction.real()) || !std::isfinite(correction.imag())) return fail("aberth_not_finite");
            const Complex updated = lambda - correction;
            values_[k] = updated;
            value_re[k] = updated.real();
            value_im[k] = updated.imag();
            // Converged at the rounding level, or stagnating just above it.
            const double size = std::sqrt(std::norm(correction)), previous = last[static_cast<std::size_t>(k)];
            const double magnitude = std::sqrt(std::norm(updated));
            if (size <= 4.0 * eps * magnitude || (size <= 1e-11 * magnitude && size > 0.5 * previous))
                done[static_cast<std::size_t>(k)] = 1;
            last[static_cast<std::size_t>(k)] = size;
        }
        if (!active) break;
    }
    if (sweeps_ == max_sweeps) return fail("aberth_no_convergence");
    return true;
}

bool RankUpdateEigen::eigenvectors() {
    const Eigen::Index n = poles_.size(), m = Ut_.cols();
    resolvents_.resize(n, n);
    dominant_.resize(static_cast<std::size_t>(n));
    Z_.resize(m, n);
    T_.resize(m, n);
    // Per root: w~_j = l~_j = 1 on a component j that both eigenvectors have, and
    //   (I - K_j) z = v~_j,  t' (I - K_j) = u~_j',  K_j = sum_{i != j} v~_i u~_i' / (lambda - d_i),
    // the eigen-equation without its row j (the eigenvalue condition), so w~_i = (u~_i' z) /
    // (lambda - d_i) for i != j; no division by lambda - d_j (a mode the update hardly moves has
    // lambda = d_j to the last bit). j maximizes |w~_j l~_j| of the eigenvectors one step of
    // inverse iteration on M(lambda) gives: their products sum to l~ w~ != 0, so the largest is at
    // least 1/n of it and I - K_j is as well conditioned as the eigenvalue allows; a nearest-pole
    // rule fails where the update does not reach that pole (u~_j or v~_j = 0 there).
    Small M(m, m), unused(m, m);
    SmallLu<max_rank> lu;
    Complex z[max_rank], t[max_rank];
    for (Eigen::Index k = 0; k < n; ++k) {
        const Complex lambda = values_[k];
        re_ = lambda.real() - pole_re_.array();
        im_ = lambda.imag() - pole_im_.array();
        inv_ = (re_.array().square() + im_.array().square()).inverse();
        // An exact hit (a root on its pole h) is left out of the sums and is j.
        Eigen::Index j = -1;
        if (!inv_.allFinite()) {
            inv_.maxCoeff(&j);
            inv_[j] = 0.0;
        }
        basis_.col(0) = re_.cwiseProduct(inv_);
        basis_.col(1) = -im_.cwiseProduct(inv_);
        resolvents_.col(k).real() = basis_.col(0);
        resolvents_.col(k).imag() = basis_.col(1);
        secular_matrices(false, M, unused);  // M(lambda), or I - K_h at a hit
        if (j < 0) {
            double size = 1.0;  // M = I - ...: singular at a root, so its identity sets the scale
            for (Eigen::Index b = 0; b < m; ++b)
                for (Eigen::Index a = 0; a < m; ++a) size = std::max(size, std::abs(M(a, b)));
            if (!lu.factor(M, eps * size)) return fail("eigenvector_singular");
            for (Eigen::Index a = 0; a < m; ++a) z[a] = t[a] = 1.0;
            lu.solve(z);
            lu.solve_transposed(t);
            const CVec right = Ut_ * Eigen::Map<const CVec>(z, m), left = Vt_.transpose() * Eigen::Map<const CVec>(t, m);
            // |w~_i l~_i|^2 = |u~_i' z|^2 |t' v~_i|^2 / |lambda - d_i|^4.
            (right.cwiseAbs2().cwiseProduct(left.cwiseAbs2()).cwiseProduct(inv_.cwiseAbs2())).maxCoeff(&j);
            // I - K_j = M + v~_j u~_j' / (lambda - d_j).
            const Complex r_j = resolvents_(j, k);
            for (Eigen::Index b = 0; b < m; ++b)
                for (Eigen::Index a = 0; a < m; ++a) M(a, b) += r_j * Vt_(a, j) * Ut_(j, b);
        }
        dominant_[static_cast<std::size_t>(k)] = j;
        if (!lu.factor(M)) return fail("eigenvector_singular");
        for (Eigen::Index a = 0; a < m; ++a) {
            z[a] = Vt_(a, j);
            t[a] = Ut_(j, a);
        }
        lu.solve(z);
        lu.solve_transposed(t);
        for (Eigen::Index a = 0; a < m; ++a) {
            Z_(a, k) = z[a];
            T_(a, k) = t[a];
        }
    }
    // w~_k = (lambda_k - D)^-1_{i != j} U~ z_k + e_j, l~_k = t_k' V~' (lambda_k - D)^-1_{i != j} + e_j',
    // all at once: two n x m x n products (entry j, R_j (u~_j' z) = 1 up to the eigenvalue's error, set to 1).
    modal_right_.resize(n, n);
    blas_product(Ut_, 'N', Z_, 'N', modal_right_);
    modal_right_.array() *= resolvents_.array();
    modal_left_.resize(n, n);
    blas_product(T_, 'T', Vt_, 'N', modal_left_);
    modal_left_.array() *= resolvents_.transpose().array();
    for (Eigen::Index k = 0; k < n; ++k) {
        modal_right_(dominant_[static_cast<std::size_t>(k)], k) = 1.0;
        modal_left_(k, dominant_[static_cast<std::size_t>(k)]) = 1.0;
    }
    // To A's coordinates: w = S diag(s) w~ (rows of a 2x2 block), l = l~ diag(s)^-1 S^-1 (its columns).
    modal_right_ = scale_.asDiagonal() * modal_right_;
    modal_left_ = modal_left_ * scale_.cwiseInverse().asDiagonal();
    right_ = modal_right_;
    left_ = modal_left_;
    for (const Block& block : blocks_) {
        if (block.size == 1) continue;
        const Eigen::Index s = block.start;
        right_.row(s) = block.s[0][0] * modal_right_.row(s) + block.s[0][1] * modal_right_.row(s + 1);
        right_.row(s + 1) = block.s[1][0] * modal_right_.row(s) + block.s[1][1] * modal_right_.row(s + 1);
        left_.col(s) = block.s_inv[0][0] * modal_left_.col(s) + block.s_inv[1][0] * modal_left_.col(s + 1);
        left_.col(s + 1) = block.s_inv[0][1] * modal_left_.col(s) + block.s_inv[1][1] * modal_left_.col(s + 1);
    }
    // Unit w, l w = 1; the condition numbers ||w|| ||l|| / |l w|.
    condition_ = 0.0;
    for (Eigen::Index k = 0; k < n; ++k) {
        const double right_norm = right_.col(k).norm();
        const Complex pairing = left_.row(k) * right_.col(k);
        const double condition = right_norm * left_.row(k).norm() / std::abs(pairing);
        if (!(condition < max_condition) || !std::isfinite(condition)) {
            condition_ = condition;
            return fail("eigenvector_condition");
        }
        condition_ = std::max(condition_, condition);
        right_.col(k) /= right_norm;
        left_.row(k) *= right_norm / pairing;
    }
    return true;
}

bool RankUpdateEigen::verify(const Mat& A, const std::vector<Eigen::Index>& starts, const Mat& U, const Mat& Vt) {
    const Eigen::Index n = A.rows();
    // F W - W Lambda and L F - Lambda L, F = A + U V' applied blockwise and through the thin factors.
    residual_right_.resize(n, n);
    residual_left_.resize(n, n);
    double norm_A = 0.0;
    for (std::size_t b = 0; b + 1 < starts.size(); ++b) {
        const Eigen::Index s = starts[b];
        if (starts[b + 1] - s == 1) {
            norm_A += A(s, s) * A(s, s);
            residual_right_.row(s) = A(s, s) * right_.row(s);
            residual_left_.col(s) = A(s, s) * left_.col(s);
            continue;
        }
        const double a = A(s, s), bb = A(s, s + 1), c = A(s + 1, s), e = A(s + 1, s + 1);
        norm_A += a * a + bb * bb + c * c + e * e;
        residual_right_.row(s) = a * right_.row(s) + bb * right_.row(s + 1);
        residual_right_.row(s + 1) = c * right_.row(s) + e * right_.row(s + 1);
        residual_left_.col(s) = a * left_.col(s) + c * left_.col(s + 1);
        residual_left_.col(s + 1) = bb * left_.col(s) + e * left_.col(s + 1);
    }
    const double size_F = std::sqrt(norm_A) + U.norm() * Vt.norm();
    // The thin products by ZGEMM (blas_product; Eigen's complex products run on SSE2 here).
    thin_.resize(Vt.rows(), n);
    blas_product(Vt.cast<Complex>(), 'N', right_, 'N', thin_);
    blas_product(U.cast<Complex>(), 'N', thin_, 'N', residual_right_, 1.0, 1.0);
    residual_right_ -= right_ * values_.asDiagonal();
    thin_.resize(n, U.cols());
    blas_product(left_, 'N', U.cast<Complex>(), 'N', thin_);
    blas_product(thin_, 'N', Vt.cast<Complex>(), 'N', residual_left_, 1.0, 1.0);
    residual_left_ -= values_.asDiagonal() * left_;
    const Vec right_norms = residual_right_.colwise().norm().transpose();
    const Vec left_norms = residual_left_.rowwise().norm().cwiseQuotient(left_.rowwise().norm());
    residual_ = std::max(right_norms.maxCoeff(), left_norms.maxCoeff()) / size_F;
    constexpr double max_residual = 1e-12;
    if (!(residual_ <= max_residual)) return fail("eigen_residual");
    // L W = I on a fixed vector (n^2, not the n^3 product).
    CVec probe(n);
    for (Eigen::Index i = 0; i < n; ++i) probe[i] = std::cos(1.0 + 0.618 * static_cast<double>(i));
    const CVec back = left_ * (right_ * probe);
    if (!((back - probe).norm() <= 1e3 * eps * condition_ * probe.norm())) return fail("biorthogonality");
    // Distinct eigenvalues: a repeated one makes the basis defective or its condition arbitrary.
    // Squared distances against (1e-10 (|lambda_k| + |lambda_i|))^2, vectorized.
    const Eigen::ArrayXd value_re = values_.real(), value_im = values_.imag(), size = values_.cwiseAbs();
    for (Eigen::Index k = 0; k + 1 < n; ++k) {
        const Eigen::Index rest = n - k - 1;
        const Eigen::ArrayXd distance = (value_re.tail(rest) - value_re[k]).square() + (value_im.tail(rest) - value_im[k]).square();
        if (((distance - 1e-20 * (size.tail(rest) + size[k]).square()) <= 0.0).any()) return fail("repeated_eigenvalue");
    }
    return true;
}

bool RankUpdateEigen::decompose(const Mat& A, const std::vector<Eigen::Index>& starts, const Mat& U, const Mat& Vt) {
    failure_ = "";
    condition_ = residual_ = 0.0;
    sweeps_ = 0;
    if (U.cols() > max_rank || U.cols() != Vt.rows() || U.rows() != A.rows() || Vt.cols() != A.rows())
        return fail("rank");
    if (!modal_basis(A, starts, U, Vt)) return false;
    if (!find_roots()) return false;
    if (!eigenvectors()) return false;
    return verify(A, starts, U, Vt);
}

}  // namespace flexloc::control::detail
