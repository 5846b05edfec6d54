// Internal to hinf_common (hinf_are.cpp, hinf_gamma_min.cpp): the spectral radius of X Y, which
// the coupling condition of the ARE solution and gamma_min's refinement both use.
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

}  // namespace flexloc::hinf::detail
