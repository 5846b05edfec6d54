// Internal (not SDK): the mixed-precision refinement of a Gramian that control::h2_squared runs on
// every closed loop (docs/numerics.md, "Mixed-precision Gramian refinement").
#pragma once

#include "core/schur_solvers.hpp"
#include "flexloc/double_double.hpp"
#include "flexloc/types.hpp"

namespace flexloc::control::detail {

/// When refine_gramian may stop on a predicted correction (gramian_refinement.cpp).
struct RefinementPrediction {
    bool stop = true;  // false: always form the next residual (the loop as before the prediction)
    /// Lower bound of the first step's contraction rate: h2_squared passes the observability
    /// Gramian's first_rate to the controllability Gramian (see predicted_stop_margin).
    double first_rate = 0.0;
    /// false: the residual's product always by the dense kernel (tests compare the two ways).
    bool sparse_product = true;
};

struct RefinedGramian {
    DoubleDoubleMat L;  // the Gramian, hi + lo (hi is hi + lo rounded to double)
    int residuals = 0;  // double-double residuals formed, the first one included
    int corrections = 0;  // corrections added to L
    /// The last correction was added without forming its residual: the correction after it was
    /// predicted below `predicted_stop_margin` times double precision of L.
    bool predicted_stop = false;
    /// The first correction's size relative to L, the larger in balanced and original coordinates:
    /// the estimate of the contraction rate of the first step (0 without a first correction).
    double first_rate = 0.0;
};

/// The margin of the predicted stop: the next correction is predicted as (contraction rate) x
/// (this correction), and the loop stops when that is below 2^-53 x this margin of ||L|| in the
/// original coordinates. Below 2^-53 ||L|| the full loop stops there as well, so both return the
/// same bits. Measured on 2,608 refinements of the thesis cases (docs/numerics.md): the next
/// correction was at most 1.7e3 times the prediction after the first step and 4e3 times after
/// later ones, once the controllability Gramian's first rate is bounded below by the
/// observability Gramian's (both solve with one Schur form; on its own the first rate
/// under-predicted by up to 1.6e5 on hinf_exact at sensor noise 1e-5).
inline constexpr double predicted_stop_margin = 1e-4;

/// The residual's product M L runs over the nonzeros of M (transposed_double_double_product_symmetric)
/// up to this share of nonzero entries, densely (double_double_product's blocked kernel) above it.
/// Both give the same bits; the value only decides the cost. From the kernels' instructions per
/// Dot2 step (callgrind: dense 5.0, sparse 3.9 on the 202-state plate loop, 5.3 on the 42-state
/// beam's), not tuned further (docs/performance.md, branch `gr`).
inline constexpr double sparse_product_density = 0.8;

/// Refines L for M L + L M' + Q = 0 from `first` (its double-precision solution), where M is A or,
/// with `transposed`, A' for the Schur form A = U S U' in `factor`; `scale` maps the balanced
/// coordinates of A to the original ones (L_original = diag(scale) L diag(scale)). Residuals in
/// double-double, corrections M E + E M' = -R solved on S in double; a step is kept when it halves
/// the residual (at most 4 steps); stop when a correction is below double precision of L in the
/// original coordinates, or (`prediction.stop`) when the next one is predicted to be far below it,
/// without forming the residual that would show it. `row` is scratch.
RefinedGramian refine_gramian(const Mat& M, const DoubleDoubleMat& Q, const SchurFactor& factor, bool transposed,
                              const Mat& first, const Vec& scale, Mat& row,
                              const RefinementPrediction& prediction = {});

}  // namespace flexloc::control::detail
