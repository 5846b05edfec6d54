// flexloc engine: checks what plugins return against the SDK contract (structure.hpp,
// controller.hpp; docs/design.md, "Derivative contract"), so a plugin that breaks it is reported
// by name and rule instead of crashing the host or silently losing a gradient.
//
// Each check throws flexloc::Error (exit 1) for a broken shape rule, naming the plugin, the rule
// and the sizes, or flexloc::NumericalError("plugin_value_not_finite") (exit 3) for a NaN/Inf.
#pragma once

#include "flexloc/controller.hpp"
#include "flexloc/plant.hpp"
#include "flexloc/structure.hpp"

#include <string>
#include <vector>

namespace flexloc::engine {

/// The structure's design space: n names, bounds of size n with lower <= upper, a start point of
/// size n. Returns n.
int check_design_space(const std::string& plugin, const std::vector<std::string>& variables, const Bounds& bounds,
                       const Vec& x0);

/// A ModalPlant: N > 0 frequencies, all positive; N damping ratios >= 0; disturbance_input
/// N x n_d, control_input N x n_u, sensor_output n_u x N, error_output n_e x N; labels empty or
/// of sizes n_d, n_u, n_e; every value finite. With `derivatives`, every derivative list holds
/// exactly `design_size` entries of its value's shape; without, each list is empty or complete.
void check_modal_plant(const std::string& plugin, const ModalPlant& plant, int design_size, bool derivatives);

/// A weighting's GeneralizedPlant of `modal` (N modes, n_d disturbances, n_u pairs, n_y sensors,
/// n_e errors): A n x n, B1 n x (n_d + n_y), B2 n x n_u, C1 (n_u + n_e) x n, C2 n_y x n, D11,
/// D12, D21, D22 to match; physical_states = 2 N <= n; blocks of size 1 or 2 covering 0..n-1 in
/// order; labels empty or one per channel; every value finite; derivatives as for the modal plant.
void check_generalized_plant(const std::string& plugin, const GeneralizedPlant& plant, const ModalPlant& modal,
                             int design_size, bool derivatives);

/// An Evaluation: J finite; with request.gradient a gradient of `design_size` finite entries
/// (without, empty or of that size); every table with one label per row and per column.
void check_evaluation(const std::string& plugin, const Evaluation& evaluation, int design_size,
                      const EvaluationRequest& request);

}  // namespace flexloc::engine
