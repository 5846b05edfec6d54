#include "gradient_descent.hpp"

#include "optimizer_support.hpp"

#include "flexloc/errors.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace flexloc::optim {

Options<GradientDescentOptions> gradient_descent_options() {
    using O = GradientDescentOptions;
    Options<O> o;
    add_line_search_options(o);
    o.real("step_tolerance", &O::step_tolerance, "bound scale",
           "stop when ||x_{k+1} - x_k|| < step_tolerance * smallest bound width")
        .above(0.0);
    o.real("min_step", &O::min_step, "bound scale", "line search gives up when t < min_step * smallest bound width")
        .above(0.0);
    o.check("min_step", [](const O& v) { return v.min_step < v.initial_step; }, "must be smaller than initial_step",
            "use e.g. 1e-12");
    return o;
}

GradientDescent::GradientDescent(GradientDescentOptions options) : options_(options) {}

namespace {

bool finite(const Vec& v) { return v.allFinite(); }

}  // namespace

OptimizationResult GradientDescent::minimize(Problem& problem, const Vec& x0) {
    const std::string who = "gradient_descent";
    RunBook book(problem);
    OptimizationResult result;

    const ConstraintSet* constraints = check_start(problem, x0, who);

    const int n = problem.dimension();
    const Bounds box = problem.bounds();
    const double scale = bound_scale(box, n);
    const double t0 = options_.initial_step * scale;
    const double eps = options_.step_tolerance * scale;
    const double t_min = options_.min_step * scale;
    const double inf = std::numeric_limits<double>::infinity();
    const Vec lower = box.lower.size() == n ? box.lower : Vec::Constant(n, -inf);
    const Vec upper = box.upper.size() == n ? box.upper : Vec::Constant(n, inf);

    // At the start point a NumericalError propagates: there is nothing to fall back to.
    Vec x = x0;
    ObjectiveValue current = problem.evaluate(x, true);
    if (!std::isfinite(current.J) || current.gradient.size() != n || !finite(current.gradient))
        throw NumericalError("non_finite_objective",
                             fmt::format("{}: J or its gradient is not finite at the start point {} (J = {})", who,
                                         format_vector(x), current.J));
    book.record(result, 0, x, current.J, current.gradient.norm(), 0.0);

    for (int k = 1; k <= options_.max_iterations; ++k) {
        // Steepest-descent direction with the components that push against an active bound
        // removed, so a pair pressed against one bound still slides along the others. A variable
        // within t_min of a bound counts as on it (otherwise the step cut would be below t_min).
        Vec s = -current.gradient;
        std::vector<bool> pinned(n, false);
        for (int i = 0; i < n; ++i) {
            if ((s[i] < 0 && x[i] - lower[i] <= t_min) || (s[i] > 0 && upper[i] - x[i] <= t_min)) {
                s[i] = 0.0;
                pinned[i] = true;
            }
        }
        const double projected_norm = s.norm();
        if (projected_norm == 0.0) {
            book.finish(result, x, current.J, k - 1,
                        fmt::format("projected gradient is zero (gradient norm {:.3g}, every nonzero component "
                                    "pushes against an active bound)",
                                    current.gradient.norm()),
                        true);
            return result;
        }
        s /= projected_norm;
        const double slope = current.gradient.dot(s);  // = -||P g|| < 0

        // Largest step that keeps x + t s inside the box.
        double t_bound = inf;
        for (int i = 0; i < n; ++i) {
            if (pinned[i] || s[i] == 0.0) continue;
            const double room = s[i] > 0 ? (upper[i] - x[i]) / s[i] : (lower[i] - x[i]) / s[i];
            t_bound = std::min(t_bound, room);
        }
        double t = std::min(t0, t_bound);
        const bool cut_by_bound = t_bound <= t0;

        // Backtracking (Boyd & Vandenberghe): shrink t until the Armijo test holds. Trial points
        // where the problem cannot be evaluated (NumericalError) or that violate constraints are
        // rejected the same way.
        std::string last_rejection;
        bool last_rejection_was_armijo = false;
        std::string first_other_rejection;  // a rejection that is not a failed Armijo test
        bool accepted = false;
        Vec x_trial;
        ObjectiveValue trial;
        while (t >= t_min) {
            x_trial = x + t * s;
            // Land exactly on the bounds (t_bound step) and keep roundoff from leaving the box.
            x_trial = x_trial.cwiseMax(lower).cwiseMin(upper);
            if (cut_by_bound && t == t_bound) {
                for (int i = 0; i < n; ++i) {
                    if (pinned[i] || s[i] == 0.0) continue;
                    const double room = s[i] > 0 ? (upper[i] - x[i]) / s[i] : (lower[i] - x[i]) / s[i];
                    if (room <= t_bound) x_trial[i] = s[i] > 0 ? upper[i] : lower[i];
                }
            }
            last_rejection_was_armijo = false;
            if (constraints) {
                // Branches of conditional constraints fixed at the start point (the patches keep
                // their order, see plugins/constraints/common/README.md).
                const Vec g = constraints->values_on_branch(x_trial, x0);
                int worst = 0;
                g.maxCoeff(&worst);
                if (g[worst] > 0.0) {
                    last_rejection = fmt::format("constraint '{}' violated (g = {:.3g})",
                                                 constraints->names()[worst], g[worst]);
                    if (first_other_rejection.empty()) first_other_rejection = last_rejection;
                    t *= options_.beta_hat;
                    continue;
                }
            }
            try {
                trial = problem.evaluate(x_trial, false);
            } catch (const NumericalError& e) {
                last_rejection = fmt::format("cannot evaluate at t = {:.3g}: {}", t, e.what());
                if (first_other_rejection.empty()) first_other_rejection = last_rejection;
                t *= options_.beta_hat;
                continue;
            }
            if (!std::isfinite(trial.J) || trial.J > current.J + options_.alpha_hat * t * slope) {
                last_rejection = fmt::format("Armijo test failed at t = {:.3g} (J = {:.10g}, needed <= {:.10g})", t,
                                             trial.J, current.J + options_.alpha_hat * t * slope);
                last_rejection_was_armijo = std::isfinite(trial.J);
                if (!last_rejection_was_armijo && first_other_rejection.empty()) first_other_rejection = last_rejection;
                t *= options_.beta_hat;
                continue;
            }
            try {
                trial = problem.evaluate(x_trial, true);
            } catch (const NumericalError& e) {
                last_rejection = fmt::format("gradient cannot be evaluated at t = {:.3g}: {}", t, e.what());
                t *= options_.beta_hat;
                continue;
            }
            if (trial.gradient.size() != n || !finite(trial.gradient)) {
                last_rejection = fmt::format("gradient not finite at t = {:.3g}", t);
                t *= options_.beta_hat;
                continue;
            }
            accepted = true;
            break;
        }

        if (!accepted) {
            // Every trial down to t_min failed. When those trials include steps shorter than the
            // step tolerance and they failed the Armijo test, no better point exists along the
            // descent direction at the resolution asked for: the iterate is stationary.
            const bool stationary = last_rejection_was_armijo && t_min <= eps;
            book.finish(result, x, current.J, k - 1,
                        fmt::format("line search found no acceptable step down to t = {:.3g} (min_step {:.3g}); "
                                    "last rejection: {}; projected gradient norm {:.3g}",
                                    t / options_.beta_hat, t_min, last_rejection, projected_norm),
                        stationary);
            return result;
        }

        const double step = (x_trial - x).norm();
        x = x_trial;
        current = trial;
        book.record(result, k, x, current.J, current.gradient.norm(), step);

        // A step cut short by a bound may be tiny without meaning convergence: the next
        // iteration slides along that bound.
        const bool bound_hit = cut_by_bound && t == t_bound;
        if (step < eps && !bound_hit) {
            // A short step forced by trial points that could not be evaluated (or were infeasible)
            // means the iterate sits at the edge of that region, not at a stationary point.
            const bool forced = !first_other_rejection.empty();
            book.finish(result, x, current.J, k,
                        fmt::format("step length {:.3g} < step tolerance {:.3g} (gradient norm {:.3g}){}", step, eps,
                                    current.gradient.norm(),
                                    forced ? fmt::format("; the step was shortened by rejected trial points, so "
                                                         "this is the edge of the admissible region, not a "
                                                         "minimum: {}",
                                                         first_other_rejection)
                                           : std::string()),
                        !forced);
            return result;
        }
    }
    book.finish(result, x, current.J, options_.max_iterations,
                fmt::format("reached max_iterations = {} (last step {:.3g}, gradient norm {:.3g})",
                            options_.max_iterations, result.history.back().step, current.gradient.norm()),
                false);
    return result;
}

}  // namespace flexloc::optim
