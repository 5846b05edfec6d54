// Internal (not SDK): the exact zero test of derivative matrices that the pipeline skips work on.
#pragma once

#include <Eigen/Core>

namespace flexloc::detail {

/// Whether every entry of M is (+-)0, by one vectorized pass: a sum of absolute values is at least
/// its largest term (so no underflow to 0), and NaN or Inf entries make it nonzero. Eigen's
/// (M.array() != 0).any() goes entry by entry (~4x the instructions on beam_modal's derivatives).
template <class Derived>
bool exactly_zero(const Eigen::MatrixBase<Derived>& M) {
    return M.cwiseAbs().sum() == 0.0;
}

}  // namespace flexloc::detail
