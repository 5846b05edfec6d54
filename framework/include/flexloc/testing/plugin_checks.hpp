// flexloc SDK test helpers, header-only: finite-difference checks a plugin author runs on a
// structure's modal_plant and a controller's evaluate, with nothing but the SDK (no test
// framework, no flexloc build tree). See examples/ and docs/writing-plugins.md.
//
//   const auto check = flexloc::testing::check_modal_plant_derivatives(beam, x);
//   if (!check.passed) { std::cerr << check.report; return 1; }
//
// Each check evaluates the analytic derivatives at x, compares them with central differences
// (step h * max(1, |x_k|), the stencil shifted to stay inside the design bounds), and reports the
// worst relative error ||fd - analytic|| / max(||fd||, ||analytic||, floor) with what it was.
// Size violations of the derivative contract (types.hpp) are failures too, never a crash.
#pragma once

#include "flexloc/controller.hpp"
#include "flexloc/modal.hpp"
#include "flexloc/structure.hpp"
#include "flexloc/weights.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <string>
#include <vector>

namespace flexloc::testing {

struct DerivativeCheck {
    bool passed = true;
    double max_relative_error = 0.0;
    std::string worst;   ///< which entry had the largest error, e.g. "control_input / pair1.x"
    std::string report;  ///< one line per compared quantity and variable, then the verdict
};

struct CheckOptions {
    double tolerance = 1e-6;  ///< largest accepted relative error
    double step = 1e-6;       ///< relative finite-difference step
    /// Differences smaller than this times the largest value's norm count as zero (a derivative
    /// that is exactly zero is compared absolutely).
    double floor = 1e-9;
};

namespace detail {

inline void fail(DerivativeCheck& check, const std::string& what) {
    check.passed = false;
    check.report += "FAIL " + what + "\n";
}

inline void compare(DerivativeCheck& check, const std::string& what, const Mat& analytic, const Mat& fd, double scale,
                    const CheckOptions& options) {
    if (analytic.rows() != fd.rows() || analytic.cols() != fd.cols()) {
        fail(check, fmt::format("{}: derivative is {} x {}, the value {} x {}", what, analytic.rows(), analytic.cols(),
                                fd.rows(), fd.cols()));
        return;
    }
    const double norm = std::max({fd.norm(), analytic.norm(), options.floor * std::max(scale, 1e-300)});
    const double error = norm > 0.0 ? (fd - analytic).norm() / norm : 0.0;
    if (!std::isfinite(error)) {
        fail(check, what + ": not finite");
        return;
    }
    check.report += fmt::format("     {:<40} relative error {:.3e}\n", what, error);
    if (error > check.max_relative_error) {
        check.max_relative_error = error;
        check.worst = what;
    }
    if (error > options.tolerance) check.passed = false;
}

// x + t e_k for t = -h, +h, shifted to stay inside [lower, upper]; returns h.
inline double stencil(const Vec& x, const Bounds& bounds, int k, double step, Vec& minus, Vec& plus) {
    const double h = step * std::max(1.0, std::abs(x[k]));
    double centre = x[k];
    if (bounds.lower.size() == x.size()) centre = std::max(centre, bounds.lower[k] + h);
    if (bounds.upper.size() == x.size()) centre = std::min(centre, bounds.upper[k] - h);
    minus = x;
    plus = x;
    minus[k] = centre - h;
    plus[k] = centre + h;
    return h;
}

inline void finish(DerivativeCheck& check, const CheckOptions& options) {
    check.report += fmt::format("{}: worst relative error {:.3e}{} (tolerance {:.1e})\n",
                                check.passed ? "PASSED" : "FAILED", check.max_relative_error,
                                check.worst.empty() ? "" : " at " + check.worst, options.tolerance);
}

}  // namespace detail

/// Checks every derivative modal_plant(x, true) returns (omega, disturbance_input,
/// control_input, sensor_output, error_output) against central differences of modal_plant(., false).
/// The stencil is centred at x (or shifted inside the bounds), so x should be away from a point
/// where the model changes discontinuously (e.g. a pair crossing a mesh node or another pair).
inline DerivativeCheck check_modal_plant_derivatives(const StructureModel& structure, const Vec& x,
                                                     const CheckOptions& options = {}) {
    DerivativeCheck check;
    const std::vector<std::string> names = structure.design_variables();
    const auto n = static_cast<std::size_t>(x.size());
    if (names.size() != n) {
        detail::fail(check, fmt::format("design_variables() has {} names for a design vector of {}", names.size(), n));
        detail::finish(check, options);
        return check;
    }
    const ModalPlant plant = structure.modal_plant(x, true);
    using Member = const DMat ModalPlant::*;
    const std::vector<std::pair<std::string, Member>> matrices = {
        {"disturbance_input", &ModalPlant::disturbance_input},
        {"control_input", &ModalPlant::control_input},
        {"sensor_output", &ModalPlant::sensor_output},
        {"error_output", &ModalPlant::error_output}};
    bool sizes_ok = plant.omega.d.size() == n;
    if (!sizes_ok) detail::fail(check, fmt::format("omega carries {} derivatives for {} design variables", plant.omega.d.size(), n));
    for (const auto& [name, member] : matrices)
        if ((plant.*member).d.size() != n) {
            detail::fail(check, fmt::format("{} carries {} derivatives for {} design variables", name,
                                            (plant.*member).d.size(), n));
            sizes_ok = false;
        }
    if (!sizes_ok) {
        detail::finish(check, options);
        return check;
    }
    const Bounds bounds = structure.design_bounds();
    for (std::size_t k = 0; k < n; ++k) {
        Vec minus, plus;
        const double h = detail::stencil(x, bounds, static_cast<int>(k), options.step, minus, plus);
        // The analytic derivative at the stencil's centre (x unless it was shifted).
        const Vec centre = (minus + plus) / 2.0;
        const ModalPlant at = (centre - x).norm() == 0.0 ? plant : structure.modal_plant(centre, true);
        const ModalPlant lo = structure.modal_plant(minus, false), hi = structure.modal_plant(plus, false);
        detail::compare(check, "omega / " + names[k], at.omega.d[k], (hi.omega.value - lo.omega.value) / (2 * h),
                        at.omega.value.norm(), options);
        for (const auto& [name, member] : matrices)
            detail::compare(check, name + " / " + names[k], (at.*member).d[k],
                            ((hi.*member).value - (lo.*member).value) / (2 * h), (at.*member).value.norm(), options);
    }
    detail::finish(check, options);
    return check;
}

/// The plant a controller sees in the host: the weighting's generalized plant of the modal
/// plant, block-diagonalized when the controller asks for it (engine pipeline).
inline GeneralizedPlant plant_for(const Weighting& weighting, const ControllerObjective& controller,
                                  const ModalPlant& modal) {
    GeneralizedPlant plant = weighting.generalized_plant(modal);
    return controller.needs_block_diagonal_plant() ? block_diagonalize(plant) : plant;
}

/// J (and dJ/dx) at x as `flexloc eval` computes it.
inline Evaluation evaluate_like_the_host(const StructureModel& structure, const Weighting& weighting,
                                         const ControllerObjective& controller, const Vec& x, bool gradient) {
    const ModalPlant modal = structure.modal_plant(x, gradient);
    const GeneralizedPlant plant = plant_for(weighting, controller, modal);
    EvaluationRequest request;
    request.gradient = gradient;
    return controller.evaluate(EvaluationContext{modal, plant}, request);
}

/// Static unit weights for a test (W_dist = W_er = W_in = 1, W_sn = sensor_noise), sized from
/// the structure's modal plant at x.
inline TransferFunctionWeighting unit_weighting(const StructureModel& structure, const Vec& x,
                                                double sensor_noise = 1e-3) {
    const ModalPlant m = structure.modal_plant(x, false);
    const TransferFunction one{{1.0}, {1.0}};
    SignalWeights w;
    w.disturbance.assign(m.disturbance_input.value.cols(), one);
    w.sensor_noise.assign(m.sensor_output.value.rows(), TransferFunction{{sensor_noise}, {1.0}});
    w.error.assign(m.error_output.value.rows(), one);
    w.control.assign(m.control_input.value.cols(), one);
    return TransferFunctionWeighting(w);
}

/// Checks a controller's dJ/dx at x against central differences of J on the host's pipeline.
inline DerivativeCheck check_evaluate_gradient(const StructureModel& structure, const Weighting& weighting,
                                               const ControllerObjective& controller, const Vec& x,
                                               const CheckOptions& options = {}) {
    DerivativeCheck check;
    const std::vector<std::string> names = structure.design_variables();
    const Bounds bounds = structure.design_bounds();
    const Evaluation at_x = evaluate_like_the_host(structure, weighting, controller, x, true);
    if (at_x.gradient.size() != x.size()) {
        detail::fail(check, fmt::format("evaluate returned a gradient of {} entries for {} design variables",
                                        at_x.gradient.size(), x.size()));
        detail::finish(check, options);
        return check;
    }
    for (int k = 0; k < x.size(); ++k) {
        Vec minus, plus;
        const double h = detail::stencil(x, bounds, k, options.step, minus, plus);
        const Vec centre = (minus + plus) / 2.0;
        const double analytic = (centre - x).norm() == 0.0
                                    ? at_x.gradient[k]
                                    : evaluate_like_the_host(structure, weighting, controller, centre, true).gradient[k];
        const double fd = (evaluate_like_the_host(structure, weighting, controller, plus, false).J -
                           evaluate_like_the_host(structure, weighting, controller, minus, false).J) /
                          (2 * h);
        const std::string name = k < static_cast<int>(names.size()) ? names[k] : fmt::format("x[{}]", k);
        detail::compare(check, "dJ / " + name, Mat::Constant(1, 1, analytic), Mat::Constant(1, 1, fd),
                        std::abs(at_x.J), options);
    }
    detail::finish(check, options);
    return check;
}

}  // namespace flexloc::testing
