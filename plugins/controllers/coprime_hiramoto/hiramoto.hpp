// The controller of Hiramoto et al. (Sec. 4.1.1): designed for the physical plant with damping
// neglected and without weights, where Lemma 4.1.2 gives S = Omega^2 / alpha, T = alpha Omega^-2,
// and the controller (4.15)-(4.17), K_inf = alpha K_a. The baseline of Figs. 6.7-6.8.
#pragma once

#include "flexloc/closed_loop.hpp"
#include "flexloc/controller.hpp"
#include "flexloc/options.hpp"

namespace flexloc::hiramoto {

enum class EvaluateOn {
    weighted_plant,  ///< J on the case's weighted generalized plant, comparable with the other controllers
    design_plant,    ///< J on Hiramoto's own formulation: undamped plant, w = d, z = [u; e], no weights
};

struct Parameters {
    double alpha = 100.0;
    double beta = 1.02;
    EvaluateOn evaluate_on = EvaluateOn::weighted_plant;
};

/// coprime's alpha and beta, and evaluate_on.
Options<Parameters> options();

/// (4.15)-(4.17) in the generalized plant's sign convention (y = -measured rate): A_K = A_Ka,
/// B_K = -B_Ka, C_K = alpha C_Ka, on the physical states of `modal` with damping neglected.
ControllerMatrices controller(const ModalPlant& modal, const Parameters& p);

Evaluation evaluate(const EvaluationContext& context, const Parameters& p, const EvaluationRequest& request);

}  // namespace flexloc::hiramoto
