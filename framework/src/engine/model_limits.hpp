// flexloc engine: bounded model sizes (issue 14 item 3). The structure plugins refuse a mesh that
// cannot fit before they build it (flexloc/model_size.hpp); here the host does the same for the
// generalized plant and closed loop the controller works on, and turns a std::bad_alloc that still
// happens into an error naming the stage that ran out of memory.
#pragma once

#include "engine/stage_watch.hpp"
#include "flexloc/engine/config.hpp"

#include "flexloc/errors.hpp"
#include "flexloc/structure.hpp"
#include "flexloc/weighting.hpp"

#include <new>
#include <string>

namespace flexloc::engine {

/// Bytes an evaluation with gradient needs for a plant of `plant_states` states, a closed loop of
/// twice that (the controller has the plant's order, (4.75)) and `design_size` design variables:
/// the dense closed-loop matrices, Lyapunov/Riccati workspaces and the per-variable tangents.
double closed_loop_bytes(double plant_states, double design_size);

/// Refuses with a ConfigError (naming structure.modes, or [[actuator]] when the pairs and their
/// weights dominate) a generalized plant whose closed loop cannot fit in memory_budget_bytes().
/// `modal` is the modal plant at the start point (its sizes only).
void refuse_oversized_plant(const Config& config, const SignalWeights& weights, const ModalPlant& modal,
                            int design_size);

/// std::bad_alloc with the stage it came from: "out of memory while <stage> (...)".
[[noreturn]] void throw_out_of_memory(const std::string& stage);

/// Runs `step`; a std::bad_alloc from it becomes an Error naming `stage`. A long stage is
/// reported while it runs when the CLI asked for it (StageWatch).
template <class Step>
decltype(auto) in_stage(const std::string& stage, Step&& step) {
    const StageWatch watch(stage);
    try {
        return step();
    } catch (const std::bad_alloc&) {
        throw_out_of_memory(stage);
    }
}

}  // namespace flexloc::engine
