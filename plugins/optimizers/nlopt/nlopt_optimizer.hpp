// NLopt 2.7 algorithms (local gradient-based, derivative-free, and global) on a flexloc Problem.
#pragma once

#include "flexloc/optimizer.hpp"
#include "flexloc/options.hpp"

#include <string>
#include <vector>

namespace flexloc::optim {

struct NloptOptions {
    std::string algorithm = "LD_SLSQP";  ///< LD_SLSQP, LD_MMA, LD_CCSAQ, LN_COBYLA, GN_ISRES, G_MLSL_LDS
    std::string local_algorithm = "LD_MMA";  ///< local optimizer of G_MLSL_LDS
    double xtol_rel = 1e-8;
    double ftol_rel = 1e-12;
    std::string scale_objective = "auto";  ///< NLopt sees J / |J(x0)|: "yes", "no", "auto" (LD_SLSQP only)
    int max_evaluations = 2000;
    double constraint_tolerance = 1e-8;
    long long seed = 1;
    int population = 0;  ///< GN_ISRES / MLSL population, 0: NLopt's default
};

/// The plugin's options (defaults from the struct above).
Options<NloptOptions> nlopt_options();
/// "NLOPT_XTOL_REACHED" etc. for an nlopt_result code.
std::string nlopt_result_text(int result);

class NloptOptimizer : public Optimizer {
public:
    explicit NloptOptimizer(NloptOptions options);
    OptimizationResult minimize(Problem& problem, const Vec& x0) override;

private:
    NloptOptions options_;
};

}  // namespace flexloc::optim
