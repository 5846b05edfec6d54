// Internal (not SDK): the eigen-decomposition of a rank-m update F = A + U V' of a block-diagonal
// A (1x1 and 2x2 diagonal blocks, the block-diagonalized plant of Thm 2.6.1) in O(n^2 m^2), without
// a dense Hessenberg or Schur reduction. The observer closed loop's diagonal blocks A - B2 C_K and
// A + B_K C2 are such updates (closed_loop.cpp, h2_eigen.hpp).
#pragma once

#include "flexloc/types.hpp"

#include <complex>
#include <vector>

namespace flexloc::control::detail {

using Complex = std::complex<double>;
using CMat = Eigen::MatrixXcd;
using CVec = Eigen::VectorXcd;

/// F = W diag(lambda) W^-1 for F = A + U V', A = blockdiag(1x1, 2x2 blocks starting at `starts`).
///
/// In the complex modal basis of A (A = S D S^-1, D diagonal) F~ = D + U~ V~' with U~ = S^-1 U,
/// V~' = V' S, and det(lambda - F~) = det(lambda - D) det(M(lambda)), M = I - V~'(lambda - D)^-1 U~
/// (the secular determinant). Its roots are found all at once by the Aberth-Ehrlich iteration, each
/// sweep O(n m^2) per root that has not converged.
/// Eigenvectors follow from an m x m system normalized on a component j both have: w~ = e_j +
/// sum_{i != j} e_i (u~_i' z) / (lambda - d_i) with (I - K_j) z = v~_j, K_j = sum_{i != j} v~_i u~_i' /
/// (lambda - d_i), likewise the left ones; this needs no lambda - d_j, so modes the update hardly
/// moves (lambda = d_j to working precision) get exact eigenvectors as well.
///
/// decompose() verifies what it returns (eigen-residuals of both sides, biorthogonality on a
/// random vector, distinct eigenvalues, the eigenvalue condition numbers) and returns false with
/// failure() naming the check when any fails: the caller then uses a Schur form.
class RankUpdateEigen {
public:
    /// Largest eigenvalue condition number ||w_k|| ||l_k|| (l_k w_k = 1) accepted.
    static constexpr double max_condition = 1e6;
    /// Largest m: the m x m systems live on the stack (beyond it the O(n^2 m^2) sweeps lose to a
    /// Schur form anyway).
    static constexpr int max_rank = 8;
    using Small = Eigen::Matrix<Complex, Eigen::Dynamic, Eigen::Dynamic, 0, max_rank, max_rank>;

    /// `starts`: first state of each diagonal block of A plus a final entry n; A's other entries
    /// are ignored (the caller checks that they are zero). U is n x m, Vt = V' is m x n.
    bool decompose(const Mat& A, const std::vector<Eigen::Index>& starts, const Mat& U, const Mat& Vt);

    /// Eigenvalues, one per pole of A in state order (the root the iteration took from it).
    const CVec& values() const { return values_; }
    /// Right eigenvectors W (columns, unit 2-norm) and W^-1 (rows: the left eigenvectors l_k with
    /// l_k w_k = 1), in A's coordinates.
    const CMat& right() const { return right_; }
    const CMat& left() const { return left_; }
    /// max_k ||w_k|| ||l_k||, the largest eigenvalue condition number.
    double condition() const { return condition_; }
    /// Largest relative eigen-residual ||F w - lambda w|| / (||F||_est ||w||) of either side.
    double residual() const { return residual_; }
    int sweeps() const { return sweeps_; }
    const char* failure() const { return failure_; }

private:
    bool fail(const char* why) {
        failure_ = why;
        return false;
    }
    bool modal_basis(const Mat& A, const std::vector<Eigen::Index>& starts, const Mat& U, const Mat& Vt);
    bool find_roots();
    // Fills basis_ with (lambda - d_i)^-1 (and squared); false when lambda is exactly a pole.
    bool resolvent(Complex lambda, bool squares);
    void secular_matrices(bool derivative, Small& M, Small& Mp);
    bool eigenvectors();
    bool verify(const Mat& A, const std::vector<Eigen::Index>& starts, const Mat& U, const Mat& Vt);

    // The modal basis: per block its start, size, S and S^-1 (2x2, or 1 for a 1x1 block).
    struct Block {
        Eigen::Index start = 0, size = 1;
        Complex s[2][2] = {{1.0, 0.0}, {0.0, 1.0}}, s_inv[2][2] = {{1.0, 0.0}, {0.0, 1.0}};
    };
    std::vector<Block> blocks_;
    CVec poles_;               // d
    Vec scale_;                // s: the balancing of the modal coordinates
    Vec pole_re_, pole_im_;    // d, split for the vectorized reciprocals
    CMat Ut_, Vt_;             // U~ (n x m), V~' (m x n)
    CVec values_;
    CMat right_, left_;
    CMat modal_right_, modal_left_;
    Vec re_, im_, inv_;  // scratch of length n
    Mat basis_;          // n x 4: Re, Im of (lambda - d_i)^-1 and of its square
    Mat terms_;          // n x 2 m^2: Re, Im of V~(a, i) U~(i, b), column a + b m
    Mat sums_;
    CMat resolvents_;    // column k: (lambda_k - d_i)^-1 (0 at an exact hit)
    std::vector<Eigen::Index> dominant_;  // the component j both eigenvectors of root k are normalized on
    CMat Z_, T_;         // m x n: z_k, t_k
    CMat residual_right_, residual_left_, thin_;
    double condition_ = 0.0, residual_ = 0.0;
    int sweeps_ = 0;
    const char* failure_ = "";
};

}  // namespace flexloc::control::detail
