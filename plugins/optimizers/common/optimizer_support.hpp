// Helpers shared by the optimizer plugins: wall clock and counter bookkeeping for an
// OptimizationResult, bound checks, and constraint feasibility.
#pragma once

#include "flexloc/optimizer.hpp"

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

/// Throws flexloc::Error naming the variable when x lies outside the bounds or has the wrong size.
void require_inside_bounds(const Problem& problem, const Vec& x, const std::string& who);

/// max(0, max_j g_j(x)) over the problem's constraints and its bounds (0 when feasible).
double max_violation(const Problem& problem, const Vec& x);

/// Throws flexloc::Error listing every violated constraint (name and value) when the problem's
/// ConstraintSet is violated at x by more than `tolerance`.
void require_feasible_start(const Problem& problem, const Vec& x, double tolerance, const std::string& who);

/// "[0.25, 0.65]" with 6 significant digits.
std::string format_vector(const Vec& x);

}  // namespace flexloc::optim
