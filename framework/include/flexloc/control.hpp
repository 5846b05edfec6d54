// flexloc SDK: control numerics a controller plugin builds on. Exact solvers come from SLICOT;
// everything returns or throws, never a silent NaN.
//
// Errors: inputs of the wrong shape, or "symmetric" inputs that are not, throw flexloc::Error
// (a caller's bug). NaN/Inf inputs and failed numerical conditions throw NumericalError with a
// condition name: "non_finite_input", the ones listed per function, and "slicot_bad_argument"
// (SLICOT/LAPACK rejected an argument; reported by an xerbla_ override, never an exit).
//
// "Stable" means max Re(lambda) < -100 eps ||A||_F: eigenvalues within roundoff of the imaginary
// axis count as unstable. h2_squared and hinf_norm judge it on the diagonally balanced
// D^-1 A D (LAPACK DGEBAL; same eigenvalues, resolved to eps ||D^-1 A D||); care with B and R on
// the closed-loop spectrum of SB02OD's pencil.
#pragma once

#include "flexloc/plant.hpp"
#include "flexloc/types.hpp"

#include <memory>
#include <vector>

namespace flexloc::control {

namespace detail {
struct LyapunovSolverAccess;  // core/schur_solvers.hpp: the Schur form behind a LyapunovSolver
}

/// X = X' with A X + X A' + Q = 0 (SLICOT SB03MD, Bartels-Stewart on the real Schur form);
/// Q symmetric. For stable A and Q >= 0, X is the Gramian; A need not be stable, the solution is
/// unique whenever no lambda_i + lambda_j = 0. For A' X + X A + Q = 0 pass A.transpose().
/// Throws NumericalError("lyapunov_singular") when A has eigenvalues with lambda_i + lambda_j ~ 0,
/// "lyapunov_schur_failed" when the QR algorithm does not converge.
Mat lyapunov(const Mat& A, const Mat& Q);

/// One real Schur factorization A = U S U' (Eigen RealSchur) reused by many Lyapunov equations
/// with the same A, e.g. one per design variable in the ARE derivatives (5.28)-(5.29). Each
/// solve costs two n^3 transforms and a Bartels-Stewart sweep on S; no new factorization.
/// Conditions as for lyapunov().
/// With Balancing::diagonal the form is of D^-1 A D (LAPACK DGEBAL, power-of-two D: exact), as
/// the closed-loop H2 solvers factor their blocks; the solutions are those of A. Such a factor of
/// A - B2 C_K can be handed to evaluate_observer_closed_loop (ObserverGains::A11_factor).
enum class Balancing { none, diagonal };
class LyapunovSolver {
public:
    explicit LyapunovSolver(const Mat& A, Balancing balancing = Balancing::none);
    ~LyapunovSolver();
    LyapunovSolver(LyapunovSolver&&) noexcept;
    LyapunovSolver& operator=(LyapunovSolver&&) noexcept;

    /// X = X' with A X + X A' + Q = 0 (Q symmetric).
    Mat solve(const Mat& Q) const;
    /// X = X' with A' X + X A + Q = 0 (Q symmetric).
    Mat solve_transposed(const Mat& Q) const;
    /// max Re(lambda(A)), from the factorization.
    double spectral_abscissa() const;
    Eigen::Index size() const;
    /// The A given to the constructor (unbalanced).
    const Mat& matrix() const;
    Balancing balancing() const;

private:
    friend struct detail::LyapunovSolverAccess;
    struct Factor;
    Mat solve_impl(const Mat& Q, bool transposed) const;
    std::unique_ptr<Factor> factor_;
};

/// Stabilizing X = X' >= 0 with A' X + X A - X G X + Q = 0 (SLICOT SB02MD, Schur method);
/// G = B R^-1 B' and Q symmetric positive semidefinite.
/// The returned X is checked: finite, symmetric (to sqrt(eps) relative) and A - G X stable.
/// Throws NumericalError("care_no_stabilizing_solution") when there is none (or a check fails;
/// the message names the check and the value), "care_schur_failed" when the Schur reduction or
/// reordering fails.
Mat care(const Mat& A, const Mat& G, const Mat& Q);

/// Stabilizing X of A'X + XA - X B B' X + Q = 0 by simplified (chord) Newton-Kleinman steps from
/// a stabilizing start: every step solves (A - B B' X0)' E + E (A - B B' X0) + Res(X) = 0 on the
/// one real Schur form of the start's closed loop, in its Schur coordinates (the residual after a
/// step is -(D G E + E G D + E G E) with D = X - X0, G = B B': rank 2 m, updated there in
/// O(n^2 m)), then again from the residual formed anew at the result (at most three such
/// rounds; the last one's first step must be below 1e-13 ||X||). For a start within a
/// few per cent of X (the diagonal AREs (4.71)-(4.72) on lightly damped plants) each step
/// contracts the error ~25x, where a Newton step costs one more Schur form. `X`: the start on
/// entry, the solution on success (symmetric). Returns
/// false (X unspecified) when A - B B' X0 is not stable, a step does not halve the previous one,
/// a round takes 200 steps, the rounds do not converge or an iterate is not finite: the caller then takes full Newton steps or SB02MD. The result's
/// own closed loop is not checked here (the caller factors A - B B' X anyway).
bool care_simplified_newton(const Mat& A, const Mat& B, const Mat& Q, Mat& X);

/// Stabilizing X of A'X + XA - (XB + L) R^-1 (B'X + L') + Q = 0 without forming R^-1
/// (SLICOT SB02OD, generalized Schur method on the extended pencil): use it when R is badly
/// scaled or tiny. L may be empty (no cross term); R may be indefinite but not singular.
/// Checks X like the overload above, with closed loop A - B R^-1 (B'X + L').
/// A solve that fails as "care_no_stabilizing_solution" is retried with the symplectic scaling
/// X = 4^k X~ balancing the pencil's B and Q blocks, then from the stable eigenvectors of the
/// (scaled) Hamiltonian in long double (margin at eps_ld ||H||); the error names every attempt.
/// Throws NumericalError("care_no_stabilizing_solution"), "care_singular_r", "care_schur_failed",
/// "care_failed" (singular extended pencil).
/// `margin_factor`: the closed loop counts as stable when max Re(lambda) < -margin_factor eps ||A_cl||_F
/// (default 100, as everywhere). A filter ARE with tiny sensor noise has huge, low-rank observer
/// gains (||A_cl||_F ~ 1e9 for noise 1e-5) next to a genuine pole close to the rate sensors' zero
/// at s = 0; its eigenvalues are accurate to about eps ||A_cl||, so such callers may pass ~1.
Mat care(const Mat& A, const Mat& B, const Mat& Q, const Mat& R, const Mat& L, double margin_factor = 100.0);

/// A'X + XA - X G X + Q = 0 (G, Q symmetric) from the stable invariant subspace of the Hamiltonian
/// [A, -G; -Q, -A'] balanced by a diagonal similarity (LAPACK DGEBAL JOB = 'S', then DGEES with
/// the eigenvalues Re < 0 ordered first), X = U2 U1^-1. For a G many orders of magnitude above A
/// and Q in a few directions (a filter ARE with tiny sensor noise, G = C2'C2 / noise^2: ||G|| ~
/// 5e16 on the Sec. 6.1 beam at noise 1e-5), where SB02MD, which scales G and Q by one scalar,
/// puts the Hamiltonian's eigenvalue pair nearest 0 on the wrong side; the balanced form resolves
/// it (residual 1e-13 .. 1e-10 there). "Stabilizing" is judged on the Hamiltonian's own stable
/// eigenvalues, max Re < -margin_factor eps ||D^-1 H D||_F (the closed loop A - G X has
/// ||.|| ~ 1e9 there, its eigenvalues are not resolved), like care(A, B, Q, R, L) on its pencil.
/// Throws NumericalError("care_no_stabilizing_solution") when the balanced Hamiltonian does not
/// split into n stable and n unstable eigenvalues, U1 is singular or a check fails.
Mat care_balanced_hamiltonian(const Mat& A, const Mat& G, const Mat& Q, double margin_factor = 100.0);

/// The equation of care(A, B, Q, R, L) from the stable invariant subspace of its Hamiltonian in
/// long double (care's last retry when SB02OD fails; R is inverted, in long double). For a
/// solution that SB02OD returns but that is not stabilizing in extended precision (see
/// CareRefinement::start_stabilizing). Conditions as care.
Mat care_long_double(const Mat& A, const Mat& B, const Mat& Q, const Mat& R, const Mat& L, double margin_factor = 100.0);

/// Newton refinement in extended precision of a stabilizing solution X0 of
///   A'X + XA - X (P P' - N N') X + M M' = 0
/// (the H-infinity AREs (4.23)-(4.24) in factored form; N empty for an LQR/Kalman ARE). Every
/// step forms the residual from the factors in long double and solves the Newton step
/// (A - G X)'E + E(A - G X) + R = 0 on a balanced double-precision real Schur form (kept for the
/// following steps while they contract), accumulating X in long double, so the result is limited
/// by cond * 1e-19 instead of cond * 1e-16: for AREs with huge low-rank gains (sensor noise 1e-5,
/// Table 6.2: G ~ 1e10 C2'C2) SB02OD's solution carries a residual of 1e-11..3e-6 relative to
/// the ARE's terms that a double-precision residual cannot remove (and may sit on the wrong side
/// of a slow closed-loop pole). The result is judged on one balanced double-precision Schur form
/// of A - G X at the returned X (which care_derivatives reuses for the same equation and X);
/// where it, the start's or a step's form is not stable, the steps are repeated each on its own
/// long-double Schur form. The
/// iterate whose own step is smallest is kept; stops two steps after it once its residual is
/// below 1e-12, or after `max_steps`; X0 comes back unchanged if no step improves it.
/// Residuals are ||R||_F / (||A'X||_F + ||X G X||_F + ||M M'||_F). Never throws on a bad step.
struct CareRefinement {
    Mat X;
    double initial_residual = 0.0, residual = 0.0;
    int steps = 0;
    /// False when A - G X0 is not stable on the long-double Schur form: X0 is then not the
    /// stabilizing solution (a slow closed-loop pole on the wrong side) and comes back unchanged.
    bool start_stabilizing = true;
};
CareRefinement refine_care(const Mat& A, const Mat& P, const Mat& N, const Mat& M, const Mat& X0, int max_steps = 16);

/// One direction of change of the factored ARE of refine_care (empty matrix = no change).
struct CareDirection {
    Mat dA, dP, dN, dM;
};
/// dX along each direction for the stabilizing X of refine_care's ARE: the Lyapunov equations
///   (A - G X)' dX + dX (A - G X) + dA'X + X dA - X dG X + dQ = 0,
///   dG = dP P' + P dP' - dN N' - N dN',  dQ = dM M' + M dM'
/// ((5.28)-(5.29), (5.32)-(5.33)), right-hand sides formed from the factors in long double and
/// solved on a double Schur form of A - G X, each solution corrected against its long-double
/// residual while the corrections contract (same reason as refine_care: with huge low-rank gains
/// a plain double solve loses the derivative along the slow closed-loop modes); a solve whose
/// corrections stall goes to the long-double Schur form. The form is refine_care's own when X is
/// what it returned for the same A, P, N, M on this thread (the last two are kept), else
/// factored here (bit-identical results either way). Throws NumericalError("lyapunov_singular")
/// when A - G X has lambda_i + lambda_j ~ 0.
std::vector<Mat> care_derivatives(const Mat& A, const Mat& P, const Mat& N, const Mat& M, const Mat& X,
                                  const std::vector<CareDirection>& directions);

/// max Re(lambda(A)) (Eigen's real Schur QR); -infinity for an empty A.
double spectral_abscissa(const Mat& A);

/// H-infinity norm of (A, B, C, D) (SLICOT AB13DD, relative accuracy 1e-10); D may be empty
/// (zero). A must be stable: otherwise NumericalError("unstable_system"); "hinf_failed" when
/// AB13DD does not converge.
double hinf_norm(const Mat& A, const Mat& B, const Mat& C, const Mat& D);

/// Closed-loop H2^2 = trace(C L_c C'), A L_c + L_c A' + B B' = 0 (3.21), and its directional
/// derivatives by one adjoint Gramian L_o (A' L_o + L_o A + C' C = 0):
///   dJ = trace(L_o (dA L_c + L_c dA' + dB B' + B dB')) + 2 trace(dC L_c C').
/// dA, dB, dC hold one matrix per design variable, or are empty (that derivative is zero); all
/// empty means no gradient. An empty matrix inside a list is a zero derivative too.
/// Cost: one real Schur form of A shared by both Lyapunov solves, then O(n^2) per design variable
/// (each trace is a Frobenius product with L_o L_c, L_o B or C L_c).
/// An unstable A throws NumericalError("closed_loop_unstable") (the message gives max Re lambda).
struct H2Result {
    double J = 0.0;
    Vec gradient;
    Mat Lc, Lo;
    /// max Re(lambda(A)) from the Schur form the Gramians were solved on: a caller needs no
    /// separate eigenvalue computation for its stability margin.
    double spectral_abscissa = 0.0;
};
H2Result h2_squared(const Mat& A, const Mat& B, const Mat& C, const std::vector<Mat>& dA,
                    const std::vector<Mat>& dB, const std::vector<Mat>& dC);

/// The same for a closed loop (4.75)-(4.76). Its D must be zero or empty (else H2 is infinite):
/// throws NumericalError("h2_feedthrough").
H2Result h2_squared(const ClosedLoop& loop, const std::vector<Mat>& dA, const std::vector<Mat>& dB,
                    const std::vector<Mat>& dC);

}  // namespace flexloc::control

namespace flexloc::control {

/// h2_squared for a block upper-triangular A = [A11, A12; 0, A22] (an observer-based closed loop
/// in the coordinates (x, x + x_K), where A11 = A - B2 C_K and A22 = A + B_K C2): the Gramians
/// come from the Schur forms of A11 and A22 (quasi-triangular Bartels-Stewart on each block
/// equation, in the Schur coordinates) instead of one Schur form of the whole A, about 4x less work.
/// Like h2_squared it balances first (DGEBAL on A11 and on A22, exact power-of-two scalings), so
/// badly scaled states (high-gain loops with tiny noise weights) keep J to rounding. Same result,
/// gradient formula and conditions as h2_squared; dA, dB, dC refer to the full A, B, C.
H2Result h2_squared_block_triangular(const Mat& A11, const Mat& A12, const Mat& A22, const Mat& B, const Mat& C,
                                     const std::vector<Mat>& dA, const std::vector<Mat>& dB,
                                     const std::vector<Mat>& dC);

/// J = ||C (sI - A)^-1 B||_2^2 for the same block upper-triangular A, with its sensitivities to
/// the system matrices (the adjoint formula in matrix form): for any perturbation dA, dB, dC,
///   dJ = <J_A, dA> + <J_B, dB> + <J_C, dC>,  J_A = 2 L_o L_c, J_B = 2 L_o B, J_C = 2 C L_c
/// (<X, Y> = trace(X' Y)). A caller whose A, B, C are built from smaller pieces contracts these
/// with the pieces' derivatives instead of assembling full-size derivative matrices.
/// `sensitivities` = false computes J only. Conditions as h2_squared_block_triangular.
struct H2Sensitivities {
    double J = 0.0;
    Mat J_A, J_B, J_C;
    double spectral_abscissa = 0.0;
};
H2Sensitivities h2_sensitivities_block_triangular(const Mat& A11, const Mat& A12, const Mat& A22, const Mat& B,
                                                  const Mat& C, bool sensitivities = true);

}  // namespace flexloc::control
