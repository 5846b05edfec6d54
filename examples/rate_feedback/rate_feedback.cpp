#include "rate_feedback.hpp"

namespace rate_feedback {

using flexloc::Mat;

RateFeedback::RateFeedback(double gain, double time_constant) : gain_(gain), time_constant_(time_constant) {}

RateFeedback::RateFeedback(const Parameters& p) : RateFeedback(p.gain, p.time_constant) {}

flexloc::ControllerMatrices RateFeedback::matrices(int pairs, int design_size) const {
    // x_K' = -x_K / tau + (k / tau) y, u = x_K: the transfer function k / (tau s + 1) per pair.
    flexloc::ControllerMatrices K;
    K.AK.value = -Mat::Identity(pairs, pairs) / time_constant_;
    K.BK.value = gain_ / time_constant_ * Mat::Identity(pairs, pairs);
    K.CK.value = Mat::Identity(pairs, pairs);
    // K does not depend on x: one zero matrix per design variable (an empty list is not zero).
    K.AK.d.assign(design_size, Mat::Zero(pairs, pairs));
    K.BK.d.assign(design_size, Mat::Zero(pairs, pairs));
    K.CK.d.assign(design_size, Mat::Zero(pairs, pairs));
    return K;
}

flexloc::Evaluation RateFeedback::evaluate(const flexloc::EvaluationContext& context,
                                           const flexloc::EvaluationRequest& request) const {
    const flexloc::GeneralizedPlant& plant = context.plant;
    const auto pairs = static_cast<int>(plant.B2.value.cols());
    // The closed loop (4.75) and J = ||G_zw||_2^2 with its adjoint gradient (3.21); throws
    // NumericalError("closed_loop_unstable") if the loop is unstable.
    flexloc::Evaluation e =
        flexloc::evaluate_closed_loop(flexloc::close_loop(plant, matrices(pairs, plant.design_size())), request);
    e.scalars["gain"] = gain_;
    e.scalars["time_constant"] = time_constant_;
    return e;
}

}  // namespace rate_feedback
