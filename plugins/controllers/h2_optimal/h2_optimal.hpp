// The H2-optimal output-feedback controller of the generalized plant (classical H2/LQG synthesis,
// two AREs): the smallest closed-loop H2^2 any LTI controller reaches at a placement, the
// reference the thesis' designs (coprime, H-infinity) sit above and MNRD's optimistic H2^2 below.
// Not a plugin itself (plugin.cpp wraps it; the tests use it directly).
#pragma once

#include "flexloc/closed_loop.hpp"
#include "flexloc/controller.hpp"
#include "flexloc/options.hpp"

namespace flexloc::h2_optimal {

/// How dJ/dx is formed.
/// - envelope: J(x) = min over controllers K of J(P(x), K) and the optimal controller is a
///   stationary point of K -> J(P, K) (it is the minimum over all LTI controllers, so also over
///   every n-th order (A_K, B_K, C_K) near it), hence dJ/dx = dJ/dP dP/dx at fixed K: one adjoint
///   Gramian, no ARE derivative.
/// - are_sensitivities: the controller's own derivatives from the ARE sensitivities
///   ((5.28)-(5.29) for these AREs, control::care_derivatives) chained through the closed loop, as
///   coprime_exact does. Same value up to the ARE solutions' accuracy; kept as the cross-check.
enum class GradientMethod { envelope, are_sensitivities };

struct Parameters {
    GradientMethod gradient = GradientMethod::are_sensitivities;
};
/// The plugin's options.
Options<Parameters> options();

/// The design at one plant. With D12'C1 = 0, B1 D21' = 0, R1 = D12'D12, R2 = D21 D21':
///   A'X + XA - X B2 R1^-1 B2' X + C1'C1 = 0,   AY + YA' - Y C2' R2^-1 C2 Y + B1 B1' = 0,
///   F = -R1^-1 B2' X,  L = -Y C2' R2^-1,
/// the observer x^' = A x^ + B2 u + L (C2 x^ - y), u = F x^. `K` is the same controller in the
/// sign convention of evaluate_observer_closed_loop (x_K = -x^): A_K = A + B2 F + L C2, B_K = L,
/// C_K = -F; its derivatives are filled only by GradientMethod::are_sensitivities (else each is
/// an empty matrix, i.e. zero: the envelope gradient holds K fixed).
struct Design {
    Mat X, Y, F, L;
    ControllerMatrices K;
    /// J* = tr(B1' X B1) + tr(R1 F Y F') from the ARE solutions (no Gramian).
    double J_riccati = 0.0;
    /// Relative residuals of the two AREs after refinement (control::refine_care's measure).
    double x_residual = 0.0, y_residual = 0.0;
};

/// Solves both AREs (SLICOT SB02OD, which never forms R^-1, then Newton refinement in extended
/// precision; the long-double Hamiltonian when SB02OD's solution is not stabilizing there).
/// Throws NumericalError: "h2_feedthrough" (D11 != 0: every closed loop has infinite H2 norm),
/// "h2_d22" (D22 != 0), "D12_rank_deficient", "D21_rank_deficient" (a control input without
/// control weight, a sensor without noise weight), "h2_cross_terms" (D12'C1 != 0 or B1 D21' != 0,
/// i.e. dynamic control or sensor-noise weights), "care_no_stabilizing_solution" naming the ARE.
Design design(const GeneralizedPlant& plant, GradientMethod method, bool derivatives);

/// J = closed-loop H2^2 of the optimal controller, as J* = tr(B1'XB1) + tr(R1 F Y F') from the
/// refined ARE solutions; the closed loop's Gramians (block triangular in the observer-error
/// coordinates) give the same value, reported as scalar "J_gramian" (a warning if the two differ by
/// more than 1e-6 relative), the stability margin and the adjoint gradient. dJ/dx by `method`;
/// scalars "x_are_residual", "y_are_residual"; with request.tables the diagonals "x_are", "y_are".
Evaluation evaluate(const GeneralizedPlant& plant, GradientMethod method, const EvaluationRequest& request);

}  // namespace flexloc::h2_optimal
