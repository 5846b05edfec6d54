// flexloc SDK: closing the loop around a generalized plant and evaluating J = ||G_zw||_2^2.
#pragma once

#include "flexloc/controller.hpp"
#include "flexloc/plant.hpp"

#include <optional>

namespace flexloc {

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

}  // namespace flexloc
