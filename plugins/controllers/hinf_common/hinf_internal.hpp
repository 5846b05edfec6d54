// Internal to hinf_common (hinf_are.cpp, hinf_gamma_min.cpp): the spectral radius of X Y, which
// the coupling condition of the ARE solution and gamma_min's refinement both use, and the
// repair of a non-stabilizing ARE solution (exposed for its test).
#pragma once

#include "hinf.hpp"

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

/// SB02MD's stabilizing X of (4.23) at gamma, unrefined (a verdict's X): the Hamiltonian of order
/// 2n with G = B2~B2~' - B1 B1'/gamma^2 formed; false when SB02MD finds none or control::care's
/// checks refuse it (solve then asks SB02OD, which names the failure).
bool x_from_hamiltonian(const ScaledPlant& s, double gamma, Mat& X);

/// The final design's refined X of (4.23) at gamma without SB02OD's extended pencil (the QZ of
/// order 2n + m): SB02MD on the Hamiltonian of order 2n with G = B2~B2~' - B1 B1'/gamma^2 formed
/// (harmless for the X-ARE: D12~'D12~ = I and gamma is not small; the filter ARE's R = D21 D21',
/// 1e-10 at sensor noise 1e-5, stays with SB02OD), then control::refine_care from it. True (X set)
/// when SB02MD finds a solution, Newton from it starts stabilizing and reaches a relative residual
/// below 1e-12, and X >= 0 (the 1e-6 rule of `solve`); false otherwise (solve then uses SB02OD,
/// which names any failure).
bool refined_x_from_hamiltonian(const ScaledPlant& s, double gamma, Mat& X);

/// The filter ARE (4.24) at gamma from control::care_balanced_hamiltonian on (A', C2~'C2~ -
/// C1'C1/gamma^2, B1 B1'), margin factor 1 (a verdict's Y, unrefined); false when it finds none
/// (solve then asks SB02OD, which names the failure). The balancing resolves the huge low-rank G
/// of a tiny sensor noise (D21 D21' = 1e-10 at noise 1e-5) that SB02MD's scalar scaling cannot.
bool y_from_balanced_hamiltonian(const ScaledPlant& s, double gamma, Mat& Y);

/// The final design's refined Y of (4.24): control::refine_care from y_from_balanced_hamiltonian's
/// Y, under the acceptance rule of refined_x_from_hamiltonian; false otherwise (solve then uses
/// SB02OD and its refinement, which name any failure).
bool refined_y_from_balanced_hamiltonian(const ScaledPlant& s, double gamma, Mat& Y);

}  // namespace flexloc::hinf::detail
