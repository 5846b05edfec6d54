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

/// SB02MD's stabilizing X of (4.23) at gamma, unrefined: the Hamiltonian of order 2n with G =
/// B2~B2~' - B1 B1'/gamma^2 formed; false when SB02MD finds none or control::care's checks refuse
/// it. The verdicts' X from 2n = balanced_x_first_below on, below it where the balanced
/// Hamiltonian finds none (x_start).
bool x_from_hamiltonian(const ScaledPlant& s, double gamma, Mat& X);

/// The stabilizing X of (4.23) at gamma from control::care_balanced_hamiltonian on (A, B2~B2~' -
/// B1 B1'/gamma^2, C1'C1) (diagonal balancing, then the sorted real Schur form of order 2n;
/// default margin factor), unrefined; false when it finds none.
bool x_from_balanced_hamiltonian(const ScaledPlant& s, double gamma, Mat& X);

/// Below this Hamiltonian order (2n) x_start asks the balanced Hamiltonian before SB02MD: there
/// its Schur form is small_real_schur + DTRSEN (SchurFactor::lapack_schur_from = 75 in
/// core/schur_solvers.hpp), cheaper than SB02MD's sorted DGEES (beam_6_1, 2n = 42: 3.9 M against
/// 6.1 M instructions per solve). From there both run sorted DGEES at about the same cost
/// (plate_6_2, 2n = 404), and SB02MD, the verdicts' solver before, stays first.
constexpr long balanced_x_first_below = 75;
bool balanced_x_first(const ScaledPlant& s);

/// A verdict's X of (4.23): x_from_balanced_hamiltonian's, else x_from_hamiltonian's (SB02MD),
/// in the other order from balanced_x_first_below states on; false when neither finds one (solve
/// then asks SB02OD, which names the failure).
bool x_start(const ScaledPlant& s, double gamma, Mat& X);

/// The relative ARE residual Newton must reach for the final design to take its solution as
/// refined (1e-12, refine_care's floor). Only tests change it (0 forces every Newton to be
/// refused, to exercise solve's retry from the unrefined start).
extern double newton_acceptance_residual;

/// The final design's refined X of (4.23) at gamma without SB02OD's extended pencil (the QZ of
/// order 2n + m): SB02MD on the Hamiltonian of order 2n with G = B2~B2~' - B1 B1'/gamma^2 formed
/// (harmless for the X-ARE: D12~'D12~ = I and gamma is not small; the filter ARE's R = D21 D21',
/// 1e-10 at sensor noise 1e-5, stays with SB02OD), then control::refine_care from it. True (X set)
/// when SB02MD finds a solution, Newton from it starts stabilizing and reaches a relative residual
/// below 1e-12, and X >= 0 (the 1e-6 rule of `solve`); false otherwise (solve then uses SB02OD,
/// which names any failure).
bool refined_x_from_hamiltonian(const ScaledPlant& s, double gamma, Mat& X);

/// The final design's refined X of (4.23): Newton from x_from_balanced_hamiltonian's X, then from
/// SB02MD's (the other order as in x_start), each under the acceptance rule of refined_x_from_hamiltonian. `start` is set to the
/// unrefined X of x_start (empty when there is none), also when Newton is refused.
bool refined_x_from_balanced_hamiltonian(const ScaledPlant& s, double gamma, Mat& X, Mat& start);

/// The filter ARE (4.24) at gamma from control::care_balanced_hamiltonian on (A', C2~'C2~ -
/// C1'C1/gamma^2, B1 B1'), margin factor 1 (a verdict's Y, unrefined); false when it finds none
/// (solve then asks SB02OD, which names the failure). The balancing resolves the huge low-rank G
/// of a tiny sensor noise (D21 D21' = 1e-10 at noise 1e-5) that SB02MD's scalar scaling cannot.
bool y_from_balanced_hamiltonian(const ScaledPlant& s, double gamma, Mat& Y);

/// The final design's refined Y of (4.24): control::refine_care from y_from_balanced_hamiltonian's
/// Y, under the acceptance rule of refined_x_from_hamiltonian; false otherwise (solve then uses
/// SB02OD and its refinement, which name any failure).
bool refined_y_from_balanced_hamiltonian(const ScaledPlant& s, double gamma, Mat& Y);
/// The same, `start` set to the unrefined balanced Y (empty when there is none), also when Newton
/// is refused.
bool refined_y_from_balanced_hamiltonian(const ScaledPlant& s, double gamma, Mat& Y, Mat& start);

}  // namespace flexloc::hinf::detail
