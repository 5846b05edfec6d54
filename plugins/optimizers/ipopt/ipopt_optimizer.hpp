// Interior-point optimizer: Ipopt 3.11 through its TNLP interface, limited-memory Hessian.
#pragma once

#include "flexloc/optimizer.hpp"
#include "flexloc/options.hpp"

#include <string>
#include <vector>

namespace flexloc::optim {

struct IpoptOptions {
    double tolerance = 1e-8;            ///< Ipopt `tol`
    double acceptable_tolerance = 1e-6; ///< Ipopt `acceptable_tol`
    double constraint_tolerance = 1e-8; ///< Ipopt `constr_viol_tol`, also our final feasibility check
    int max_iterations = 500;           ///< Ipopt `max_iter`
    int limited_memory_history = 6;     ///< Ipopt `limited_memory_max_history`
    std::string mu_strategy = "monotone";
    bool scale_objective = true;        ///< obj_scaling_factor = 1 / |J(x0)|
    int print_level = 0;
};

/// The plugin's options (defaults from the struct above).
Options<IpoptOptions> ipopt_options();

/// Text of an Ipopt ApplicationReturnStatus code, e.g. "Solve_Succeeded".
std::string ipopt_status_text(int status);

class IpoptOptimizer : public Optimizer {
public:
    explicit IpoptOptimizer(IpoptOptions options);
    OptimizationResult minimize(Problem& problem, const Vec& x0) override;

private:
    IpoptOptions options_;
};

}  // namespace flexloc::optim
