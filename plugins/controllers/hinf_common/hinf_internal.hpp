// Internal to hinf_common (hinf_are.cpp, hinf_gamma_min.cpp): the spectral radius of X Y, which
// the coupling condition of the ARE solution and gamma_min's refinement both use, and the
// repair of a non-stabilizing ARE solution (exposed for its test).
#pragma once

#include "flexloc/types.hpp"

namespace flexloc::hinf::detail {

/// rho(X Y) with its right eigenvector v and left eigenvector u = Y v (X, Y symmetric >= 0 make
/// the eigenvalues of X Y real and non-negative, and Y X (Y v) = lambda Y v).
struct SpectralRadius {
    double value = 0.0;
    Vec v, u;
};
SpectralRadius spectral_radius(const Mat& X, const Mat& Y);
/// d rho(X Y) along (dX, dY) at fixed gamma, from the eigenvectors of `r`.
double d_spectral_radius(const SpectralRadius& r, const Mat& X, const Mat& Y, const Mat& dX, const Mat& dY);

/// A stabilizing start for control::refine_care from a solution X of A'X + XA - X (P P' - N N') X
/// + Q = 0 whose closed loop has one real eigenvalue or one complex pair with Re >= 0: X plus
/// the rank-1 or rank-2 term that mirrors it to -mu (hinf_are.cpp). Empty when the wrong-side
/// eigenvalues are not one real eigenvalue or one pair.
Mat mirrored_start(const Mat& A, const Mat& P, const Mat& N, const Mat& X);

}  // namespace flexloc::hinf::detail
