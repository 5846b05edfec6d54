// Helpers shared by the optimizer plugins: wall clock and counter bookkeeping for an
// OptimizationResult, bound checks, and constraint feasibility.
#pragma once

#include "flexloc/optimizer.hpp"
#include "flexloc/options.hpp"

#include <chrono>
#include <string>

namespace flexloc::optim {

/// Counts wall time and the Problem's evaluations from the start of one minimize() call, so a
/// Problem reused by several optimizers (flexloc compare) still gives per-run counts.
class RunBook {
public:
    explicit RunBook(Problem& problem);

    int f_evals() const;
    int g_evals() const;
    double elapsed_s() const;

    /// Appends a history record (counters taken now) and reports it to the problem.
    void record(OptimizationResult& result, int iteration, const Vec& x, double J, double gradient_norm,
                double step);
    /// Fills x, J, counters, wall time, stop reason and converged flag.
    void finish(OptimizationResult& result, const Vec& x, double J, int iterations, std::string stop_reason,
                bool converged) const;

private:
    Problem& problem_;
    int f0_, g0_;
    std::chrono::steady_clock::time_point start_;
};

/// Smallest finite width u_i - l_i over the variables, or 1 when no variable has finite bounds:
/// the length scale that relative step parameters refer to.
double bound_scale(const Bounds& bounds, int n);

/// The backtracking line-search keys of gradient_descent and mfd (Sec. 3.3 step 7), declared on
/// any options struct P with the members alpha_hat, beta_hat, initial_step and max_iterations.
template <class P>
void add_line_search_options(Options<P>& o) {
    o.real("alpha_hat", &P::alpha_hat, "", "Armijo sufficient-decrease fraction alpha_hat").in_open(0.0, 0.5);
    o.real("beta_hat", &P::beta_hat, "", "backtracking step reduction factor beta_hat").in_open(0.0, 1.0);
    o.real("initial_step", &P::initial_step, "bound scale",
           "first trial step of every line search, as a fraction of the smallest bound width")
        .above(0.0);
    o.integer("max_iterations", &P::max_iterations, "maximum number of iterations (accepted steps)").at_least(1);
}

/// The checks every optimizer makes before its first evaluation: x0 inside the bounds, and
/// feasible for the problem's constraints (Sec. 3.5 step 2; branches chosen at x0). Returns the
/// constraints, nullptr when there are none.
const ConstraintSet* check_start(const Problem& problem, const Vec& x0, const std::string& who);

/// Throws flexloc::Error naming the variable when x lies outside the bounds or has the wrong size.
void require_inside_bounds(const Problem& problem, const Vec& x, const std::string& who);

/// max(0, max_j g_j(x)) over the problem's constraints and its bounds (0 when feasible).
double max_violation(const Problem& problem, const Vec& x);

/// Throws flexloc::Error listing every violated constraint (name and value) when the problem's
/// ConstraintSet is violated at x by more than `tolerance`.
void require_feasible_start(const Problem& problem, const Vec& x, double tolerance, const std::string& who);

/// The end of a run of a smooth method that kept the start point's constraint branches (ipopt,
/// nlopt): the final point x is checked against the bounds and constraints (branches chosen at x)
/// within `tolerance` and the patches' element counts against x0; each failure is appended to
/// `reason` and makes the run not converged. Records x as the last history entry unless it is
/// already, then fills the result (iterations = history entries after the start).
void finish_smooth_run(RunBook& book, OptimizationResult& result, const Problem& problem, const Vec& x0, const Vec& x,
                       double J, std::string reason, bool converged, double tolerance);

/// "[0.25, 0.65]" with 6 significant digits.
std::string format_vector(const Vec& x);

}  // namespace flexloc::optim
