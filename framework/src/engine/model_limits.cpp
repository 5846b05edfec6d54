#include "engine/model_limits.hpp"

#include "flexloc/model_size.hpp"

#include <fmt/format.h>

namespace flexloc::engine {

namespace {

// States of the modal form of one weight: the order of its denominator.
double weight_states(const std::vector<TransferFunction>& weights) {
    double states = 0.0;
    for (const TransferFunction& w : weights) states += w.den.empty() ? 0.0 : static_cast<double>(w.den.size() - 1);
    return states;
}

}  // namespace

double closed_loop_bytes(double plant_states, double design_size) {
    const double closed_loop = 2.0 * plant_states;
    // About ten closed-loop-sized dense matrices (A_c, Schur factors, L_c, L_o, workspaces) and,
    // per design variable, a few plant-sized tangents (ARE solutions, controller matrices).
    return 8.0 * (10.0 * closed_loop * closed_loop + 6.0 * design_size * plant_states * plant_states);
}

void refuse_oversized_plant(const Config& config, const SignalWeights& weights, const ModalPlant& modal,
                            int design_size) {
    const double modal_states = 2.0 * modal.modes();
    const double channel_states = weight_states(weights.disturbance) + weight_states(weights.sensor_noise) +
                                  weight_states(weights.error) + weight_states(weights.control);
    const double states = modal_states + channel_states;
    const double bytes = closed_loop_bytes(states, design_size);
    const std::string what =
        fmt::format("a generalized plant of {:.3g} states ({:.3g} modal, {:.3g} in the weights of {} pairs and {} "
                    "disturbances), a closed loop of {:.3g} states, {} design variables",
                    states, modal_states, channel_states, modal.control_input.value.cols(),
                    modal.disturbance_input.value.cols(), 2.0 * states, design_size);
    const std::string problem = model_size_problem(bytes, what);
    if (problem.empty()) return;
    if (modal_states >= channel_states && config.has("structure.modes"))
        throw config.error("structure.modes", problem, "keep fewer modes");
    throw config.error("actuator", problem,
                       "use fewer [[actuator]] entries or static (constant) weights, which add no states");
}

void throw_out_of_memory(const std::string& stage) {
    throw Error(fmt::format("out of memory while {} (std::bad_alloc: the model is too large for this machine; "
                            "use a smaller mesh, fewer modes or fewer pairs)",
                            stage));
}

}  // namespace flexloc::engine
