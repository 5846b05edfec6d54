// Internal (not SDK): the double-double residual product of the Gramian refinement
// (gramian_refinement.cpp) for a closed-loop matrix with exact zeros. Defined in double_double.cpp,
// which is compiled without contracted multiply-adds (the error-free transformations need that).
#pragma once

#include "flexloc/double_double.hpp"
#include "flexloc/types.hpp"

#include <vector>

namespace flexloc::control::detail {

/// The nonzero entries of a matrix M by rows (compressed sparse rows): row i holds columns
/// `columns[starts[i] .. starts[i + 1])` with `values` M(i, column), in increasing column order.
struct SparseRows {
    std::vector<int> starts, columns;
    std::vector<double> values;
    Eigen::Index rows = 0, cols = 0;
    /// The nonzero entries' share of all entries (1 for a dense or empty M).
    double density() const;
};

/// `out` <- the nonzero pattern and entries of M (storage reused between calls).
void sparse_rows(const Mat& M, SparseRows& out);

/// P' = (M X)' to double-double accuracy for a symmetric, finite X (X.hi exactly symmetric), as double_double_product(M, X, P) forms P: every entry takes the same Dot2 steps in
/// the same order k = 0, 1, ..., only the zero terms M(i, k) X(k, j) are left out (they add
/// nothing to either sum), so with X.lo empty P'.hi and P'.lo are the transposes of P.hi and P.lo
/// to the bit. M X.lo (eps^2-small terms) is formed by DGEMM as there (`dense_M` is M; `scratch`
/// holds it) and added to P'.lo with one rounding: the same bits as there while the BLAS sums
/// the inner dimension in one panel (OpenBLAS: n up to a few hundred), else at most one rounding of
/// that eps^2-small term apart. Row i of M X is sum_k M(i, k) X(:, k)' (X(k, :) = X(:, k)'): the Dot2 steps run along
/// the contiguous columns of X and store column i of P' contiguously; the work is the nonzeros of
/// M times n instead of n^3. symmetric_residual gives the same R for P and P'. Why: the closed
/// loops of coprime_hiramoto are 79 % zeros (modal plant, thin couplings), those of
/// low_authority_hinf 37 % (docs/performance.md, "Issue 13: the Gramian refinement's sparse residual").
void transposed_double_double_product_symmetric(const SparseRows& M, const DoubleDoubleMat& X, const Mat& dense_M,
                                                DoubleDoubleMat& PT, Mat& scratch);

}  // namespace flexloc::control::detail
