// MNRD (Sec. 4.1.4-4.1.5, 5.11): the optimistic closed-loop values of the generalized plant,
// T_zw(jw) = P11 - P12 P12^+ P11 P21^+ P21 (the part of w -> z no controller can remove;
// frequency_response::PlantResponse), its peak (4.58) and its H2^2 (4.59)-(4.60), with
// derivatives. Not block-diagonalized.
#pragma once

#include "flexloc/controller.hpp"
#include "flexloc/options.hpp"
#include "frequency_response.hpp"

#include <vector>

namespace flexloc::mnrd {

enum class Objective { h2, hinf };

struct Parameters {
    Objective objective = Objective::h2;
    double w_min = 0.1;          ///< [rad/s] grid start for the peak search
    double w_max = 1e4;          ///< [rad/s] grid end
    int grid_points = 500;       ///< log-spaced points between w_min and w_max (plus resonances)
    double h2_tolerance = 1e-10; ///< relative error target of the adaptive Gauss-Kronrod integral
};
/// The plugin's options (defaults from the struct above); w_max > w_min is checked.
Options<Parameters> options();

/// (4.59)-(4.60): (1/pi) int_0^inf ||T(jw)||_F^2 dw by globally adaptive Gauss-Kronrod (15-31,
/// Boost.Math nodes) on panels placed from the modal data: each lightly damped resonance
/// w = c + h tan(t) over +-3 half-widths (its Lorentzian becomes constant), its tails
/// w = c +- h e^t up to half-way to the next one, a linear/log start at w = 0 and the tail
/// [w_t, inf) mapped to (0, 1]; the gradient integrates 2 Re tr(T* dT) on the same panels.
frequency_response::Value optimistic_h2sq(const frequency_response::PlantResponse& T, const Parameters& p, bool gradient);

Evaluation evaluate(const GeneralizedPlant& plant, const Parameters& p, const EvaluationRequest& request);

}  // namespace flexloc::mnrd
