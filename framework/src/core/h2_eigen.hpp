// Internal (not SDK): the observer closed loop's H2^2 and its sensitivities in the eigen
// coordinates of its two diagonal blocks, for a block-diagonal plant (closed_loop.cpp). The same
// products as BlockTriangularH2 (h2_block_triangular.hpp), without its two dense Schur forms and
// quasi-triangular solves: O(n^2 (m + p + q)) after two O(n^2 m^2) eigen-decompositions.
#pragma once

#include "core/rank_update_eigen.hpp"

namespace flexloc::control::detail {

/// The plant size from which evaluate_observer_closed_loop takes the eigen path (default 60 states:
/// J + gradient of beam_modal with 2 pairs, CPU time against the Schur path measured after the
/// ZGEMM products at 21 states 1.6x slower, 41 states equal, 61 states 1.47x faster, 81 states 2.1x,
/// 101 states 1.5x; docs/performance.md, "Issue 13, session 10"). Tests set 0 (always) or a huge
/// value (never) to compare both paths.
void set_observer_eigen_path_from(long states);
long observer_eigen_path_from();
/// How many EigenObserverH2::solve calls succeeded in this process (tests check the path is taken).
long eigen_solves();
/// Sets observer_eigen_path_from() for its lifetime and restores the previous value, also when
/// what it scopes throws (tests and benchmarks that force one path).
class ObserverEigenPathFrom {
public:
    explicit ObserverEigenPathFrom(long states) : previous_(observer_eigen_path_from()) { set_observer_eigen_path_from(states); }
    ~ObserverEigenPathFrom() { set_observer_eigen_path_from(previous_); }
    ObserverEigenPathFrom(const ObserverEigenPathFrom&) = delete;
    ObserverEigenPathFrom& operator=(const ObserverEigenPathFrom&) = delete;

private:
    long previous_;
};

/// J = ||C (sI - A~)^-1 B||_2^2 for the block-triangular observer loop A~ = [F, B2 C_K; 0, H],
/// F = A - B2 C_K, H = A + B_K C2, with A block diagonal, and J_A = 2 L_o L_c, J_B = 2 L_o B,
/// J_C = 2 C L_c in the products the observer gradient needs (as BlockTriangularH2).
///
/// With F = W1 Lambda1 W1^-1, H = W2 Lambda2 W2^-1 (RankUpdateEigen) and T = blkdiag(W1, W2),
/// L_c = T X T^H, L_o = T^-H Y T^-1, where X, Y solve the block equations of h2_block_triangular.cpp
/// with diagonal Lambda: each is an entrywise division by lambda_i + conj(mu_j) of a right-hand
/// side that is a product of thin matrices (T^-1 B, C T, W1^-1 B2, C_K W2) with the blocks already
/// solved. One object per thread: it keeps its work arrays between solves.
class EigenObserverH2 {
public:
    /// Decomposes F and H, verifies both (RankUpdateEigen::decompose) and solves the Gramians.
    /// Returns false, with failure() saying why, when a decomposition is not trusted or the loop is
    /// not clearly stable: the caller then solves by BlockTriangularH2, which also words instability.
    bool solve(const Mat& A, const std::vector<Eigen::Index>& starts, const Mat& B2, const Mat& CK, const Mat& BK,
               const Mat& C2, const Mat& B, const Mat& C);
    double J() const { return J_; }
    double spectral_abscissa() const { return abscissa_; }
    const char* failure() const { return failure_; }

    /// J_A W and J_A' V for thin W, V (2n x k): O(n^2 (kW + kV)).
    void sensitivity_products(const Mat& W, const Mat& V, Mat& JA_W, Mat& JAt_V);
    /// Block (i, j) of J_A (n x n): O(n^3).
    void sensitivity_block(int i, int j, Mat& block);
    /// J_B = 2 L_o B and J_C = 2 C L_c (thin).
    /// Without `J_B_top` J_B is its bottom n rows (formed whole here, then cut).
    void input_output_sensitivities(Mat& J_B, Mat& J_C, bool J_B_top = true);

private:
    // Z = T^H M (`adjoint`) or T^-1 M, and out = 2 Re(T Z) or 2 Re(T^-H Z), blockwise.
    void to_eigen(const Mat& M, bool adjoint, CMat& Z) const;
    void from_eigen(const CMat& Z, bool adjoint_inverse, Mat& out);
    RankUpdateEigen f1_, f2_;
    CMat X_, Y_, Bs_, Cs_, Fs_, Gs_, rhs_, thin_, thin2_, product_;
    CMat den11_, den12_, den22_;  // (lambda_i + conj(mu_j))^-1 per pair of blocks
    double J_ = 0.0, abscissa_ = 0.0;
    const char* failure_ = "";
};

}  // namespace flexloc::control::detail
