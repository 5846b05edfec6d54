// Zoutendijk's method of feasible directions (thesis Sec. 3.2.2 and the steps 1-8 of Sec. 3.5).
#pragma once

#include "flexloc/optimizer.hpp"
#include "flexloc/options.hpp"

#include <string>
#include <vector>

namespace flexloc::optim {

struct MfdOptions {
    double alpha_hat = 0.3;        ///< sufficient-decrease fraction, (0, 0.5)
    double beta_hat = 0.5;         ///< backtracking factor, (0, 1)
    double initial_step = 0.1;     ///< first trial step, times the bound scale (thesis: t := 1)
    double eps_z = 1e-4;           ///< g_j > -eps_z: constraint j is active (step 4)
    double theta = 1.0;            ///< push-off factor theta_j of every constraint (step 5a)
    double eps1 = 1e-6;            ///< stop when alpha* <= eps1 (step 5b)
    double eps2 = 1e-8;            ///< |f_{k+1} - f_k| / |f_k| <= eps2 ...          (step 7)
    double eps3 = 1e-6;            ///< ... and ||x_{k+1} - x_k|| <= eps3 * scale       (step 7)
    double min_step = 1e-8;        ///< stop when the accepted t <= min_step * scale   (step 8)
    int max_iterations = 200;
    bool keep_element_counts = true;  ///< reject steps that change a patch's element count (step 6)
};

/// The plugin's options (defaults from the struct above).
Options<MfdOptions> mfd_options();

/// Solution of the direction-finding LP (step 5a).
struct DirectionLp {
    double alpha = 0.0;  ///< alpha*
    Vec s;               ///< the direction, components in [-1, 1]
};

/// max alpha s.t. s'grad_g_j + theta_j alpha <= 0 (rows of `active_gradients`),
/// s'grad_f + alpha <= 0, -1 <= s_i <= 1, alpha >= 0; solved by GLPK's simplex. Every gradient
/// is scaled to unit length first (see README: a scaling of theta_j that makes alpha*
/// dimensionless). Throws NumericalError when GLPK fails.
DirectionLp solve_direction_lp(const Vec& grad_f, const Mat& active_gradients, const Vec& theta);

class Mfd : public Optimizer {
public:
    explicit Mfd(MfdOptions options);
    OptimizationResult minimize(Problem& problem, const Vec& x0) override;
    /// Branches of conditional constraints are chosen anew at every trial point (values(x)).
    bool keeps_start_branches() const override { return false; }

private:
    MfdOptions options_;
};

}  // namespace flexloc::optim
