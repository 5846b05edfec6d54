// The observer closed loop's H2^2 in eigen coordinates (h2_eigen.hpp).
//
// With Lambda1, Lambda2 diagonal the block equations of h2_block_triangular.cpp become, for
// X = T^-1 L_c T^-H and Y = T^H L_o T (B~ = T^-1 B, C~ = C T, A~12 = F~ G~ = (W1^-1 B2)(C_K W2)),
//   X22 = -(B~2 B~2^H) ./ (lambda2_i + conj(lambda2_j))
//   X12 = -(F~ (G~ X22) + B~1 B~2^H) ./ (lambda1_i + conj(lambda2_j))
//   X11 = -(F~ (G~ X12^H) + (.)^H + B~1 B~1^H) ./ (lambda1_i + conj(lambda1_j))
//   Y11 = -(C~1^H C~1) ./ (conj(lambda1_i) + lambda1_j)
//   Y12 = -((Y11 F~) G~ + C~1^H C~2) ./ (conj(lambda1_i) + lambda2_j)
//   Y22 = -(G~^H (F~^H Y12) + (.)^H + C~2^H C~2) ./ (conj(lambda2_i) + lambda2_j)
// and J = trace(C~ X C~^H) = Re <X, C~^H C~>: every product has a thin factor (m, p or q columns),
// so after the decompositions nothing costs n^3.
#include "core/h2_eigen.hpp"

#include "core/schur_solvers.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>

namespace flexloc::control::detail {

namespace {
std::atomic<long> eigen_path_from{60};
std::atomic<long> successful_solves{0};
}  // namespace

void set_observer_eigen_path_from(long states) { eigen_path_from = states; }
long observer_eigen_path_from() { return eigen_path_from; }
long eigen_solves() { return successful_solves; }

namespace {

// out(i, j) = (a_i + conj(b_j))^-1, vectorized in real arithmetic.
void reciprocal_sums(const CVec& a, const CVec& b, CMat& out) {
    const Eigen::Index n1 = a.size(), n2 = b.size();
    const Eigen::ArrayXd ar = a.real(), ai = a.imag(), br = b.real(), bi = b.imag();
    Eigen::ArrayXd re(n1), im(n1), inv(n1);
    out.resize(n1, n2);
    for (Eigen::Index j = 0; j < n2; ++j) {
        re = ar + br[j];
        im = ai - bi[j];
        inv = (re.square() + im.square()).inverse();
        out.col(j).real() = re * inv;
        out.col(j).imag() = -im * inv;
    }
}

// <X, Q> = sum X_ij conj(Q_ij), real part.
double real_inner(const CMat& X, const CMat& Q) {
    return (X.real().cwiseProduct(Q.real()) + X.imag().cwiseProduct(Q.imag())).sum();
}

}  // namespace

bool EigenObserverH2::solve(const Mat& A, const std::vector<Eigen::Index>& starts, const Mat& B2, const Mat& CK,
                            const Mat& BK, const Mat& C2, const Mat& B, const Mat& C) {
    failure_ = "";
    const Eigen::Index n = A.rows();
    if (!f1_.decompose(A, starts, -B2, CK)) {
        failure_ = f1_.failure();
        return false;
    }
    if (!f2_.decompose(A, starts, BK, C2)) {
        failure_ = f2_.failure();
        return false;
    }
    const CVec &l1 = f1_.values(), &l2 = f2_.values();
    abscissa_ = std::max(l1.real().maxCoeff(), l2.real().maxCoeff());
    const double size = std::max({1.0, l1.cwiseAbs().maxCoeff(), l2.cwiseAbs().maxCoeff()});
    // Near the axis the entrywise divisions lose the digits the Schur path keeps, and the Schur
    // path words instability: leave both to it.
    if (!(abscissa_ < -1e-8 * size)) {
        failure_ = "not_clearly_stable";
        return false;
    }
    const CMat &W1 = f1_.right(), &W2 = f2_.right(), &L1 = f1_.left(), &L2 = f2_.left();
    const Eigen::Index q = B.cols(), p = C.rows();
    // B~ = T^-1 B, C~ = C T, F~ = W1^-1 B2, G~ = C_K W2.
    // Every product below by ZGEMM (blas_product): Eigen's complex GEMM runs on SSE2 here.
    Bs_.resize(2 * n, q);
    blas_product(L1, 'N', B.topRows(n).cast<Complex>(), 'N', Bs_.topRows(n));
    blas_product(L2, 'N', B.bottomRows(n).cast<Complex>(), 'N', Bs_.bottomRows(n));
    Cs_.resize(p, 2 * n);
    blas_product(C.leftCols(n).cast<Complex>(), 'N', W1, 'N', Cs_.leftCols(n));
    blas_product(C.rightCols(n).cast<Complex>(), 'N', W2, 'N', Cs_.rightCols(n));
    const Eigen::Index m = B2.cols();
    Fs_.resize(n, m);
    blas_product(L1, 'N', B2.cast<Complex>(), 'N', Fs_);
    Gs_.resize(CK.rows(), n);
    blas_product(CK.cast<Complex>(), 'N', W2, 'N', Gs_);
    reciprocal_sums(l1, l1, den11_);
    reciprocal_sums(l1, l2, den12_);
    reciprocal_sums(l2, l2, den22_);
    const auto B1s = Bs_.topRows(n), B2s = Bs_.bottomRows(n);
    const auto C1s = Cs_.leftCols(n), C2s = Cs_.rightCols(n);
    X_.resize(2 * n, 2 * n);
    Y_.resize(2 * n, 2 * n);
    auto X11 = X_.topLeftCorner(n, n), X12 = X_.topRightCorner(n, n), X21 = X_.bottomLeftCorner(n, n),
         X22 = X_.bottomRightCorner(n, n);
    auto Y11 = Y_.topLeftCorner(n, n), Y12 = Y_.topRightCorner(n, n), Y21 = Y_.bottomLeftCorner(n, n),
         Y22 = Y_.bottomRightCorner(n, n);
    // Controllability Gramian from the bottom right.
    blas_product(B2s, 'N', B2s, 'C', X22, -1.0);
    X22.array() *= den22_.array();
    thin_.resize(Gs_.rows(), n);
    blas_product(Gs_, 'N', X22, 'N', thin_);
    blas_product(B1s, 'N', B2s, 'C', X12, -1.0);
    blas_product(Fs_, 'N', thin_, 'N', X12, -1.0, 1.0);
    X12.array() *= den12_.array();
    X21 = X12.adjoint();
    blas_product(Gs_, 'N', X12, 'C', thin_);
    rhs_.resize(n, n);
    blas_product(Fs_, 'N', thin_, 'N', rhs_, -1.0);
    X11 = rhs_ + rhs_.adjoint();
    blas_product(B1s, 'N', B1s, 'C', X11, -1.0, 1.0);
    X11.array() *= den11_.array();
    // Observability Gramian from the top left; J = Re <X, C~^H C~> from its right-hand sides.
    blas_product(C1s, 'C', C1s, 'N', Y11);
    double J = real_inner(X11, Y11);
    Y11.array() *= -den11_.conjugate().array();
    blas_product(C1s, 'C', C2s, 'N', Y12);
    J += 2.0 * real_inner(X12, Y12);
    thin_.resize(n, m);
    blas_product(Y11, 'N', Fs_, 'N', thin_);
    Y12 = -Y12;
    blas_product(thin_, 'N', Gs_, 'N', Y12, -1.0, 1.0);
    Y12.array() *= den12_.conjugate().array();
    Y21 = Y12.adjoint();
    thin_.resize(m, n);
    blas_product(Fs_, 'C', Y12, 'N', thin_);
    blas_product(Gs_, 'C', thin_, 'N', rhs_, -1.0);
    Y22 = rhs_ + rhs_.adjoint();
    blas_product(C2s, 'C', C2s, 'N', rhs_);
    J += real_inner(X22, rhs_);
    Y22 -= rhs_;
    Y22.array() *= den22_.conjugate().array();
    if (!X_.allFinite() || !Y_.allFinite() || !std::isfinite(J)) {
        failure_ = "gramian_not_finite";
        return false;
    }
    J_ = J;
    ++successful_solves;
    return true;
}

void EigenObserverH2::to_eigen(const Mat& M, bool adjoint, CMat& Z) const {
    const Eigen::Index n = f1_.values().size();
    Z.resize(2 * n, M.cols());
    if (adjoint) {
        blas_product(f1_.right(), 'C', M.topRows(n).cast<Complex>(), 'N', Z.topRows(n));
        blas_product(f2_.right(), 'C', M.bottomRows(n).cast<Complex>(), 'N', Z.bottomRows(n));
    } else {
        blas_product(f1_.left(), 'N', M.topRows(n).cast<Complex>(), 'N', Z.topRows(n));
        blas_product(f2_.left(), 'N', M.bottomRows(n).cast<Complex>(), 'N', Z.bottomRows(n));
    }
}

void EigenObserverH2::from_eigen(const CMat& Z, bool adjoint_inverse, Mat& out) {
    const Eigen::Index n = f1_.values().size();
    out.resize(2 * n, Z.cols());
    product_.resize(2 * n, Z.cols());
    if (adjoint_inverse) {
        blas_product(f1_.left(), 'C', Z.topRows(n), 'N', product_.topRows(n));
        blas_product(f2_.left(), 'C', Z.bottomRows(n), 'N', product_.bottomRows(n));
    } else {
        blas_product(f1_.right(), 'N', Z.topRows(n), 'N', product_.topRows(n));
        blas_product(f2_.right(), 'N', Z.bottomRows(n), 'N', product_.bottomRows(n));
    }
    out = 2.0 * product_.real();
}

void EigenObserverH2::sensitivity_products(const Mat& W, const Mat& V, Mat& JA_W, Mat& JAt_V) {
    // J_A W = 2 T^-H Y X T^H W, J_A' V = 2 T X Y T^-1 V.
    to_eigen(W, true, thin_);
    thin2_.resize(thin_.rows(), thin_.cols());
    blas_product(X_, 'N', thin_, 'N', thin2_);
    blas_product(Y_, 'N', thin2_, 'N', thin_);
    from_eigen(thin_, true, JA_W);
    to_eigen(V, false, thin_);
    thin2_.resize(thin_.rows(), thin_.cols());
    blas_product(Y_, 'N', thin_, 'N', thin2_);
    blas_product(X_, 'N', thin2_, 'N', thin_);
    from_eigen(thin_, false, JAt_V);
}

void EigenObserverH2::sensitivity_block(int i, int j, Mat& block) {
    const Eigen::Index n = f1_.values().size();
    const RankUpdateEigen* blocks[2] = {&f1_, &f2_};
    // J_A,ij = 2 Re(L_i^H (Y X)_ij W_j^H).
    rhs_.resize(n, n);
    blas_product(Y_.middleRows(i * n, n), 'N', X_.middleCols(j * n, n), 'N', rhs_);
    thin_.resize(n, n);
    blas_product(blocks[i]->left(), 'C', rhs_, 'N', thin_);
    blas_product(thin_, 'N', blocks[j]->right(), 'C', rhs_);
    block = 2.0 * rhs_.real();
}

void EigenObserverH2::input_output_sensitivities(Mat& J_B, Mat& J_C, bool J_B_top) {
    const Eigen::Index n = f1_.values().size();
    // J_B = 2 T^-H (Y B~), J_C = 2 (C~ X) T^H.
    thin2_.resize(2 * n, Bs_.cols());
    blas_product(Y_, 'N', Bs_, 'N', thin2_);
    from_eigen(thin2_, true, J_B);
    if (!J_B_top) J_B = J_B.bottomRows(n).eval();
    thin_.resize(Cs_.rows(), 2 * n);
    blas_product(Cs_, 'N', X_, 'N', thin_);
    product_.resize(thin_.rows(), 2 * n);
    blas_product(thin_.leftCols(n), 'N', f1_.right(), 'C', product_.leftCols(n));
    blas_product(thin_.rightCols(n), 'N', f2_.right(), 'C', product_.rightCols(n));
    J_C = 2.0 * product_.real();
}

}  // namespace flexloc::control::detail
