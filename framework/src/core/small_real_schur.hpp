// Internal (not SDK): a real Schur form for the small dense matrices of the closed loops (21 to
// 74 states), written for their size: SchurFactor::factor below SchurFactor::lapack_schur_from.
#pragma once

#include "flexloc/types.hpp"

namespace flexloc::control::detail {

/// Work storage of small_real_schur, kept between calls so that repeated factorizations of one
/// size allocate nothing.
struct SmallSchurWork {
    Vec hessenberg_tau, row, column;
};

/// In place A <- S, U <- the Schur vectors, A_in = U S U' with U orthogonal and S upper
/// quasi-triangular (exact zeros below the subdiagonal and between blocks). The 2x2 blocks hold
/// complex pairs in the standard form of LAPACK DLANV2 (equal diagonal, off-diagonal entries of
/// opposite sign); real pairs are split into 1x1 blocks. Householder Hessenberg reduction, then the
/// implicit double-shift QR of LAPACK DLAHQR (Ahues-Tisseur deflation, exceptional shifts every
/// 10 iterations without deflation) with its 3-element reflectors applied inline.
/// `iteration_cap`: QR iterations allowed per deflation (< 0: DLAHQR's 30 max(10, n)).
/// Returns false when A is not finite or the iteration did not converge within it (A, U then
/// hold no Schur form).
bool small_real_schur(Mat& A, Mat& U, SmallSchurWork& work, Eigen::Index iteration_cap = -1);

}  // namespace flexloc::control::detail
