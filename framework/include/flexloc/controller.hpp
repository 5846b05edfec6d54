// flexloc SDK: closed-loop criteria (Ch. 4-5). A ControllerObjective designs a controller for the
// generalized plant (or evaluates a controller-free criterion such as MNRD) and returns the
// objective J with its gradient with respect to the design vector.
#pragma once

#include "flexloc/plant.hpp"
#include "flexloc/structure.hpp"

#include <map>
#include <optional>
#include <string>
#include <vector>

namespace flexloc {

struct EvaluationRequest {
    bool gradient = true;  ///< compute dJ/dx
    bool tables = false;   ///< fill Evaluation::tables (diagonal Gramians and AREs, Tables 6.3-6.5)
    bool report = false;   ///< costly diagnostics for people (closed-loop H-inf norm...), not for optimizers
};

/// What a controller objective sees: the modal plant and the generalized plant built from it
/// (block-diagonalized when the objective asks for it).
struct EvaluationContext {
    const ModalPlant& modal;
    const GeneralizedPlant& plant;
};

/// The result of one evaluation.
struct Evaluation {
    double J = 0.0;     ///< the objective (closed-loop H2^2 for controllers)
    Vec gradient;       ///< dJ/dx, empty when not requested
    bool closed_loop_stable = false;
    double stability_margin = 0.0;  ///< max Re(lambda(A_c)), negative when stable
    /// Named scalar diagnostics: "gamma_min", "gamma", "closed_loop_hinf", ...
    std::map<std::string, double> scalars;
    /// Named vectors, e.g. "lc1_exact", "care_diag": diagonal entries in state order.
    std::map<std::string, Vec> tables;
    std::vector<std::string> warnings;
    /// The closed loop, when the objective designs a controller (for simulation and norms).
    std::optional<ClosedLoop> closed_loop;
    /// The controller x_K' = A x_K + B y, u = C x_K + D y (A_K, B_K, C_K, D_K) for the plant the
    /// objective saw, when the objective designs one. The closed loop's last states are x_K or,
    /// for an estimator-form loop (H-inf central controller), the estimation error x - x_K.
    std::optional<StateSpace> controller;
};

class ControllerObjective {
public:
    virtual ~ControllerObjective() = default;
    /// True when evaluate() wants the block-diagonalized plant of Thm 2.6.1.
    virtual bool needs_block_diagonal_plant() const { return true; }
    /// J finite; with request.gradient, one finite dJ/dx_k per design variable (plugin.hpp, "Contract"). Throws
    /// NumericalError naming the failed condition (no stabilizing ARE solution, unstable closed loop, infeasible gamma...).
    virtual Evaluation evaluate(const EvaluationContext& context, const EvaluationRequest& request) const = 0;
};

}  // namespace flexloc
