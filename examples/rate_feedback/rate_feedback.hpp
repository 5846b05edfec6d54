// Example controller plugin: decentralized first-order rate feedback on every collocated pair,
//   u_i = k / (tau s + 1) y_i,   y = -(measured rate + noise)  (the generalized plant's sign, eq. 2.56),
// i.e. u_i = -k / (tau s + 1) (rate_i + noise_i): damping for k > 0. The controller does not depend
// on the design x, so its matrices carry zero derivatives and dJ/dx is the exact adjoint gradient
// of the closed-loop H2^2 (flexloc::evaluate_closed_loop). Built outside flexloc against the
// installed SDK (docs/writing-plugins.md).
#pragma once

#include <flexloc/closed_loop.hpp>
#include <flexloc/controller.hpp>
#include <flexloc/options.hpp>

namespace rate_feedback {

/// The [controller] keys (declared in plugin.cpp); the initializers are the defaults.
struct Parameters {
    double gain = 1.0;            ///< k [N s/m]
    double time_constant = 0.01;  ///< tau [s]
};

class RateFeedback : public flexloc::ControllerObjective {
public:
    RateFeedback(double gain, double time_constant);
    explicit RateFeedback(const Parameters& p);

    /// The controller is local to each pair: J needs no block-diagonal plant.
    bool needs_block_diagonal_plant() const override { return false; }
    flexloc::Evaluation evaluate(const flexloc::EvaluationContext& context,
                                 const flexloc::EvaluationRequest& request) const override;

    /// A_K = -I / tau, B_K = k I / tau, C_K = I (one filter state per pair), each with
    /// `design_size` zero derivatives.
    flexloc::ControllerMatrices matrices(int pairs, int design_size) const;

private:
    double gain_, time_constant_;
};

}  // namespace rate_feedback
