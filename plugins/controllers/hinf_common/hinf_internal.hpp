// Internal to hinf_common (hinf_are.cpp, hinf_gamma_min.cpp): the spectral radius of X Y, which
// the coupling condition of the ARE solution and gamma_min's refinement both use, and the
// repair of a non-stabilizing ARE solution (exposed for its test).
#pragma once

#include "hinf.hpp"

#include "flexloc/control.hpp"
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

/// Below this Hamiltonian order (2n < 75, i.e. at most 37 states) x_start asks the balanced
/// Hamiltonian before SB02MD: there its Schur form is small_real_schur + DTRSEN
/// (SchurFactor::lapack_schur_from = 75 in core/schur_solvers.hpp), cheaper than SB02MD's sorted
/// DGEES (beam_6_1, 2n = 42: 3.9 M against 6.1 M instructions per solve). From there both run
/// sorted DGEES at about the same cost (plate_6_2, 2n = 404), and SB02MD, the verdicts' solver
/// before, stays first.
constexpr long balanced_x_first_below = 75;
bool balanced_x_first(const ScaledPlant& s);

/// A verdict's X of (4.23): x_from_balanced_hamiltonian's, else x_from_hamiltonian's (SB02MD),
/// in the other order from 2n = balanced_x_first_below on; false when neither finds one (solve
/// then asks SB02OD, which names the failure).
bool x_start(const ScaledPlant& s, double gamma, Mat& X);

/// The relative ARE residuals the final design holds Newton (control::refine_care) to: `newton`
/// for Newton from a Hamiltonian start (1e-12, refine_care's floor), `repaired` for the fallbacks
/// after it is refused (the refused result itself, the mirrored start, the long-double
/// Hamiltonian; 1e-10, the residual above which care_long_double refuses). Read through
/// acceptance_residuals(), per thread.
struct AcceptanceResiduals {
    double newton = 1e-12;
    double repaired = 1e-10;
};
const AcceptanceResiduals& acceptance_residuals();

/// For tests only: replaces acceptance_residuals() on the calling thread while it lives (0
/// refuses every Newton at that stage, to reach solve's fallbacks). It has no effect through
/// engine::evaluate: the hinf plugin .so links its own copy of this static library, so a test
/// must call hinf::solve (or the functions below) itself.
class AcceptanceResidualsOverride {
public:
    explicit AcceptanceResidualsOverride(AcceptanceResiduals replacement);
    ~AcceptanceResidualsOverride();
    AcceptanceResidualsOverride(const AcceptanceResidualsOverride&) = delete;
    AcceptanceResidualsOverride& operator=(const AcceptanceResidualsOverride&) = delete;

private:
    AcceptanceResiduals saved_;
};

/// A Hamiltonian start of the final design and Newton from it. `accepted`: Newton started
/// stabilizing, reached a relative residual below acceptance_residuals().newton and X >= 0 (the
/// 1e-6 rule of `solve`); newton.X is then the final design's solution. Otherwise `start` is the
/// unrefined start (empty when the Hamiltonian finds none) and `newton` the refused Newton from it,
/// which solve judges again at acceptance_residuals().repaired before its other fallbacks
/// (never a second Newton from the same start).
struct NewtonFromStart {
    Mat start;
    control::CareRefinement newton;
    bool accepted = false;
};

/// Newton on the X-ARE (4.23) from SB02MD's X (x_from_hamiltonian), under the acceptance rule of
/// NewtonFromStart (the final X of main before the balanced Hamiltonian; kept for its test).
NewtonFromStart refined_x_from_sb02md(const ScaledPlant& s, double gamma);

/// The final design's X of (4.23): Newton from x_start's first solver (the balanced Hamiltonian
/// below 2n = balanced_x_first_below, SB02MD from there), then from the other where the first has
/// none or Newton from it is refused. When both are refused, `start` and `newton` are the first
/// solver's (x_start's solution, a verdict's X at this gamma).
NewtonFromStart refined_x_from_x_start_solvers(const ScaledPlant& s, double gamma);

/// The filter ARE (4.24) at gamma from control::care_balanced_hamiltonian on (A', C2~'C2~ -
/// C1'C1/gamma^2, B1 B1'), margin factor 1 (a verdict's Y, unrefined); false when it finds none
/// (solve then asks SB02OD, which names the failure). The balancing resolves the huge low-rank G
/// of a tiny sensor noise (D21 D21' = 1e-10 at noise 1e-5) that SB02MD's scalar scaling cannot.
bool y_from_balanced_hamiltonian(const ScaledPlant& s, double gamma, Mat& Y);

/// The final design's Y of (4.24): Newton from y_from_balanced_hamiltonian's Y, under the
/// acceptance rule of NewtonFromStart.
NewtonFromStart refined_y_from_balanced_hamiltonian(const ScaledPlant& s, double gamma);

/// One ARE of the final design in both forms: Newton's A'X + XA - X (P P' - N N') X + M M' = 0
/// (control::refine_care) and SB02OD's A'X + XA - X B R^-1 B' X + Q = 0 (control::care,
/// care_long_double), on the same A.
struct FinalAre {
    const char* kind;      // "x_are" / "y_are"
    const char* psd_kind;  // "x_psd" / "y_psd"
    const char* label;     // "X-ARE (4.23)" / "Y-ARE (4.24)"
    const Mat &A, &P, &N, &M, &B, &Q, &R;
    double sb02od_margin_factor;
};

/// The final design's fallbacks where Newton from the Hamiltonian start is refused (hinf_are.cpp;
/// called by solve only). Declared here for its test (HinfRepair.FinalFallback*): its mirrored-start
/// tier needs a Hamiltonian start that passed the double-precision checks but is not stabilizing in
/// extended precision, its long-double tier a refused Newton whose long-double alternative passes
/// the same bar; no plant known reaches either through solve.
bool final_fallback(const FinalAre& are, double gamma, NewtonFromStart hamiltonian, Mat& X, Check& c);

}  // namespace flexloc::hinf::detail
