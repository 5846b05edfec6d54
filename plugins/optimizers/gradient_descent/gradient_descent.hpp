// Normalized steepest descent with a backtracking line search (thesis Sec. 3.2-3.3, step 7).
#pragma once

#include "flexloc/optimizer.hpp"
#include "flexloc/options.hpp"

namespace flexloc::optim {

struct GradientDescentOptions {
    double alpha_hat = 0.3;       ///< sufficient-decrease fraction of the Armijo test, in (0, 0.5)
    double beta_hat = 0.5;        ///< step reduction factor of the backtracking, in (0, 1)
    double initial_step = 0.1;    ///< first trial step of each line search, times the bound scale
    double step_tolerance = 1e-6; ///< stop when ||x_{k+1} - x_k|| < step_tolerance * scale
    double min_step = 1e-12;      ///< the line search gives up below min_step * scale
    int max_iterations = 200;
};

/// The plugin's options: keys, ranges and descriptions (defaults from the struct above).
Options<GradientDescentOptions> gradient_descent_options();

/// Minimizes J over the box bounds. Direction s = -P g / ||P g|| where P zeroes the components
/// pressing against an active bound; the first trial step is cut so x + t s stays in the box.
/// If the Problem has a ConstraintSet, trial points that violate it are rejected (this keeps the
/// iterates feasible but can stall on a constraint boundary: use `mfd` for such problems).
class GradientDescent : public Optimizer {
public:
    explicit GradientDescent(GradientDescentOptions options);
    OptimizationResult minimize(Problem& problem, const Vec& x0) override;

private:
    GradientDescentOptions options_;
};

}  // namespace flexloc::optim
