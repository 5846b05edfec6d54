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

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>

namespace flexloc::control::detail {

namespace {
std::atomic<long> eigen_path_from{100};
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
    Bs_.resize(2 * n, q);
    Bs_.topRows(n).noalias() = L1 * B.topRows(n).cast<Complex>();
    Bs_.bottomRows(n).noalias() = L2 * B.bottomRows(n).cast<Complex>();
    Cs_.resize(p, 2 * n);
    Cs_.leftCols(n).noalias() = C.leftCols(n).cast<Complex>() * W1;
    Cs_.rightCols(n).noalias() = C.rightCols(n).cast<Complex>() * W2;
    Fs_.noalias() = L1 * B2.cast<Complex>();
    Gs_.noalias() = CK.cast<Complex>() * W2;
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
    X22.noalias() = -B2s * B2s.adjoint();
    X22.array() *= den22_.array();
    thin_.noalias() = Gs_ * X22;
    X12.noalias() = -B1s * B2s.adjoint();
    X12.noalias() -= Fs_ * thin_;
    X12.array() *= den12_.array();
    X21 = X12.adjoint();
    thin_.noalias() = Gs_ * X21;
    rhs_.noalias() = -Fs_ * thin_;
    X11 = rhs_ + rhs_.adjoint();
    X11.noalias() -= B1s * B1s.adjoint();
    X11.array() *= den11_.array();
    // Observability Gramian from the top left; J = Re <X, C~^H C~> from its right-hand sides.
    Y11.noalias() = C1s.adjoint() * C1s;
    double J = real_inner(X11, Y11);
    Y11.array() *= -den11_.conjugate().array();
    Y12.noalias() = C1s.adjoint() * C2s;
    J += 2.0 * real_inner(X12, Y12);
    thin_.noalias() = Y11 * Fs_;
    Y12.noalias() = -Y12 - thin_ * Gs_;
    Y12.array() *= den12_.conjugate().array();
    Y21 = Y12.adjoint();
    thin_.noalias() = Fs_.adjoint() * Y12;
    rhs_.noalias() = -Gs_.adjoint() * thin_;
    Y22 = rhs_ + rhs_.adjoint();
    rhs_.noalias() = C2s.adjoint() * C2s;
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
        Z.topRows(n).noalias() = f1_.right().adjoint() * M.topRows(n).cast<Complex>();
        Z.bottomRows(n).noalias() = f2_.right().adjoint() * M.bottomRows(n).cast<Complex>();
    } else {
        Z.topRows(n).noalias() = f1_.left() * M.topRows(n).cast<Complex>();
        Z.bottomRows(n).noalias() = f2_.left() * M.bottomRows(n).cast<Complex>();
    }
}

void EigenObserverH2::from_eigen(const CMat& Z, bool adjoint_inverse, Mat& out) const {
    const Eigen::Index n = f1_.values().size();
    out.resize(2 * n, Z.cols());
    if (adjoint_inverse) {
        out.topRows(n).noalias() = 2.0 * (f1_.left().adjoint() * Z.topRows(n)).real();
        out.bottomRows(n).noalias() = 2.0 * (f2_.left().adjoint() * Z.bottomRows(n)).real();
    } else {
        out.topRows(n).noalias() = 2.0 * (f1_.right() * Z.topRows(n)).real();
        out.bottomRows(n).noalias() = 2.0 * (f2_.right() * Z.bottomRows(n)).real();
    }
}

void EigenObserverH2::sensitivity_products(const Mat& W, const Mat& V, Mat& JA_W, Mat& JAt_V) {
    // J_A W = 2 T^-H Y X T^H W, J_A' V = 2 T X Y T^-1 V.
    to_eigen(W, true, thin_);
    thin2_.noalias() = X_ * thin_;
    thin_.noalias() = Y_ * thin2_;
    from_eigen(thin_, true, JA_W);
    to_eigen(V, false, thin_);
    thin2_.noalias() = Y_ * thin_;
    thin_.noalias() = X_ * thin2_;
    from_eigen(thin_, false, JAt_V);
}

void EigenObserverH2::sensitivity_block(int i, int j, Mat& block) {
    const Eigen::Index n = f1_.values().size();
    const RankUpdateEigen* blocks[2] = {&f1_, &f2_};
    // J_A,ij = 2 Re(L_i^H (Y X)_ij W_j^H).
    rhs_.noalias() = Y_.middleRows(i * n, n) * X_.middleCols(j * n, n);
    thin_.noalias() = blocks[i]->left().adjoint() * rhs_;
    block.noalias() = 2.0 * (thin_ * blocks[j]->right().adjoint()).real();
}

void EigenObserverH2::input_output_sensitivities(Mat& J_B, Mat& J_C) {
    const Eigen::Index n = f1_.values().size();
    // J_B = 2 T^-H (Y B~), J_C = 2 (C~ X) T^H.
    thin2_.noalias() = Y_ * Bs_;
    from_eigen(thin2_, true, J_B);
    thin_.noalias() = Cs_ * X_;
    J_C.resize(thin_.rows(), 2 * n);
    J_C.leftCols(n).noalias() = 2.0 * (thin_.leftCols(n) * f1_.right().adjoint()).real();
    J_C.rightCols(n).noalias() = 2.0 * (thin_.rightCols(n) * f2_.right().adjoint()).real();
}

void EigenObserverH2::gramians(Mat& Lc, Mat& Lo) {
    const Eigen::Index n = f1_.values().size();
    const RankUpdateEigen* blocks[2] = {&f1_, &f2_};
    Lc.resize(2 * n, 2 * n);
    Lo.resize(2 * n, 2 * n);
    // L_c = T X T^H, L_o = T^-H Y T^-1, block by block.
    for (int i = 0; i < 2; ++i)
        for (int j = 0; j < 2; ++j) {
            rhs_.noalias() = blocks[i]->right() * X_.block(i * n, j * n, n, n);
            Lc.block(i * n, j * n, n, n).noalias() = (rhs_ * blocks[j]->right().adjoint()).real();
            rhs_.noalias() = blocks[i]->left().adjoint() * Y_.block(i * n, j * n, n, n);
            Lo.block(i * n, j * n, n, n).noalias() = (rhs_ * blocks[j]->left()).real();
        }
    Lc = (0.5 * (Lc + Lc.transpose())).eval();
    Lo = (0.5 * (Lo + Lo.transpose())).eval();
}

}  // namespace flexloc::control::detail
