// Internal (not SDK): the block upper-triangular H2 solver behind h2_squared_block_triangular and
// h2_sensitivities_block_triangular (control.hpp), with its Gramians kept in Schur coordinates so
// that a caller needing J_A = 2 L_o L_c only in products with thin matrices (the observer closed
// loop, closed_loop.cpp) pays O(n^2 k) per product instead of forming the dense 2n x 2n J_A.
#pragma once

#include "core/schur_solvers.hpp"
#include "flexloc/types.hpp"

namespace flexloc::control::detail {

/// J = ||C (sI - A)^-1 B||_2^2 for A = [A11, A12; 0, A22] and its sensitivities
/// J_A = 2 L_o L_c, J_B = 2 L_o B, J_C = 2 C L_c (control.hpp, h2_sensitivities_block_triangular).
/// One object per thread: it keeps its work arrays between solves.
class BlockTriangularH2 {
public:
    /// Factors A11, A22 (balanced, see h2_block_triangular.cpp), solves both Gramians, returns J.
    /// Throws NumericalError("closed_loop_unstable") etc. as h2_squared_block_triangular.
    double solve(const Mat& A11, const Mat& A12, const Mat& A22, const Mat& B, const Mat& C);
    /// The same with a low-rank coupling A12 = F G (F n1 x r, G r x n2), e.g. B2 C_K of an observer
    /// loop: the coupling's basis change and its four products in the block equations are thin
    /// (O(n^2 r) instead of O(n^3)) when 2 r < n1.
    /// `A11_factor`: a balanced factorization of A11 made by the caller (LyapunovSolver with
    /// Balancing::diagonal), used instead of factoring A11 when its matrix() equals A11 entry by
    /// entry (then J and the sensitivities are bit-identical to factoring here); else ignored.
    double solve_low_rank(const Mat& A11, const Mat& F, const Mat& G, const Mat& A22, const Mat& B, const Mat& C,
                          const LyapunovSolver* A11_factor = nullptr);
    /// Whether the last solve_low_rank took its A11_factor.
    bool reused_A11_factor() const { return reused_A11_factor_; }
    double spectral_abscissa() const { return abscissa_; }

    /// J_A W and J_A' V for thin W, V (n x k): O(n^2 (kW + kV)) without J_A, or through the product
    /// Y X of the Gramians in Schur coordinates (n^3 once) when kW + kV > n makes that cheaper.
    void sensitivity_products(const Mat& W, const Mat& V, Mat& JA_W, Mat& JAt_V);
    /// Row block `rows` (0 or 1; -1 for both) of J_A [W1; W2], or with `transposed` of
    /// J_A' [W1; W2] (W1 n1 x k, W2 n2 x k): an empty W1 or W2 stands for a zero block, and only
    /// the asked rows are formed, so for block-sparse thin inputs (the observer loop's
    /// [-C_K'; C_K'], [0; C2'], [B2; 0], [0; B_K]) none of the products sensitivity_products spends
    /// on zero blocks or unused rows. `through_YX`: by the product Y X of the Gramians (the blocks
    /// of it used, each formed once until the next solve, n^3 / 4; then O(n_i n_j k) per block),
    /// what a caller with more columns in all its products than states wants (as
    /// sensitivity_products); else by X and Y, O(n^2 k).
    void sensitivity_rows_product(int rows, bool transposed, const Mat& W1, const Mat& W2, Mat& out,
                                  bool through_YX);
    /// Block (i, j) of J_A (i, j in {0, 1}; n_i x n_j): O(n^3 / 4), not the whole J_A; its block of
    /// Y X is kept, so a block that sensitivity_rows_product (or another block call) formed is not
    /// formed again.
    void sensitivity_block(int i, int j, Mat& block);
    /// The dense J_A (2n x 2n): O(n^3).
    void sensitivity(Mat& J_A);
    /// J_B = 2 L_o B and J_C = 2 C L_c (thin); without `J_B_top` only J_B's bottom n2 rows.
    void input_output_sensitivities(Mat& J_B, Mat& J_C, bool J_B_top = true);
    /// The Gramians L_c, L_o in the original coordinates (symmetrized).
    void gramians(Mat& Lc, Mat& Lo);

    struct Work {
        SchurFactor f1, f2;
        Mat balanced, a11, a22, A12s, Fs, Gs, Bs, Cs, X, Y, YX, rhs, rev, row, product, thin, thin2;
        Mat schur_inputs[2];  // sensitivity_rows_product's Z_j = U_j' D_j^(+-1) W_j
        Vec balance;  // D
    };

private:
    void factor_blocks(const Mat& A11, const Mat& A22, const Mat& B, const Mat& C, long coupling_rows,
                       long coupling_cols, const LyapunovSolver* A11_factor = nullptr);
    double solve_gramians(bool low_rank);
    void form_YX();
    // Block (i, j) of Y X alone, for the callers that use only some blocks (sensitivity_rows_product,
    // sensitivity_block); sets have_YX_ once all four exist.
    void form_YX_block(int i, int j);
    Work w_;
    double abscissa_ = 0.0;
    bool have_YX_ = false;                                        // all of Y X
    bool have_YX_block_[2][2] = {{false, false}, {false, false}};  // its blocks
    bool reused_A11_factor_ = false;
};

}  // namespace flexloc::control::detail
