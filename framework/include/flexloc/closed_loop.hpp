// flexloc SDK: closing the loop around a generalized plant and evaluating J = ||G_zw||_2^2.
#pragma once

#include "flexloc/controller.hpp"
#include "flexloc/plant.hpp"

#include <memory>
#include <optional>

namespace flexloc {

namespace control {
class LyapunovSolver;  // flexloc/control.hpp
}

/// A dynamic output-feedback controller x_K' = A_K x_K + B_K y, u = C_K x_K (D_K = 0),
/// with exactly plant.design_size() derivatives each (zeros where K ignores x; plugin.hpp, "Contract").
struct ControllerMatrices {
    DMat AK, BK, CK;
};

/// Closed loop (4.75)-(4.76) with derivatives:
///   A_c = [A, B2 C_K; B_K C2, A_K], B_c = [B1; B_K D21], C_c = [C1, D12 C_K], D_c = D11.
struct DClosedLoop {
    DMat A, B, C, D;
    /// The controller whose loop this is (A_K, B_K, C_K, D_K values), when known: close_loop()
    /// sets it and evaluate_closed_loop() passes it on to Evaluation::controller.
    std::optional<StateSpace> controller;
};
DClosedLoop close_loop(const GeneralizedPlant& plant, const ControllerMatrices& K);

/// The common tail of every controller objective: checks stability of A_c
/// (NumericalError("closed_loop_unstable") naming max Re lambda), computes J = H2^2 (3.21) and its
/// adjoint gradient, fills closed_loop_stable, stability_margin, the closed loop, and with
/// request.report the closed-loop H-inf norm ("closed_loop_hinf").
Evaluation evaluate_closed_loop(const DClosedLoop& loop, const EvaluationRequest& request);

/// evaluate_closed_loop for an observer-based controller, A_K = A - B2 C_K + B_K C2 (the coprime
/// controllers (4.77)): in the coordinates (x, x + x_K) the closed loop is block upper triangular,
/// [A - B2 C_K, B2 C_K; 0, A + B_K C2], so J comes from two half-size Schur forms
/// (control::h2_squared_block_triangular). Throws Error if A_K does not have that form.
Evaluation evaluate_observer_closed_loop(const GeneralizedPlant& plant, const ControllerMatrices& K,
                                         const EvaluationRequest& request);

/// An observer-based controller given by its gains alone (SDK 3.1): A_K = A - B2 C_K + B_K C2 is
/// implied, and so are its derivatives dA - dB2 C_K - B2 dC_K + dB_K C2 + B_K dC2 (product rule).
/// B_K is n x n_y and C_K n_u x n for the plant's n states; each carries exactly
/// plant.design_size() derivatives of its shape (zero matrices where it does not depend on x), as
/// ControllerMatrices does.
struct ObserverGains {
    DMat BK, CK;
    /// Optional: A - B2 C_K factored by the caller (LyapunovSolver with Balancing::diagonal, e.g.
    /// coprime_exact's solve of (5.28) at the final S). The block-triangular solve takes its Schur
    /// form instead of factoring the block again when matrix() is, entry by entry, the
    /// A - B2 C_K formed here as B2_CK = B2 * C_K, A - B2_CK; any other factor is ignored.
    std::shared_ptr<const control::LyapunovSolver> A11_factor = nullptr;  // = nullptr: ObserverGains{BK, CK} stays warning-free under -Wextra
};

/// evaluate_observer_closed_loop for a controller whose A_K is the observer form of its gains
/// (ObserverGains): the same J and gradient as with ControllerMatrices holding that A_K and its
/// derivatives, but no n x n dA_K is formed or checked, by the controller or here (the gradient
/// contracts dA_K through its pieces, closed_loop.cpp), which saves O(n^2 (n_u + n_y)) per design
/// variable. Evaluation::controller holds the A_K formed here. A controller whose dA_K is not that
/// derivative (one held fixed while the plant moves) passes ControllerMatrices instead.
Evaluation evaluate_observer_closed_loop(const GeneralizedPlant& plant, const ObserverGains& K,
                                         const EvaluationRequest& request);

}  // namespace flexloc
