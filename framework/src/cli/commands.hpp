#pragma once

#include "flexloc/types.hpp"

#include <exception>
#include <string>
#include <vector>

namespace flexloc::cli {

// Exit codes: 0 success; 1 runtime error; 2 usage or config error; 3 numerical failure;
// 4 check-gradient beyond tolerance.
inline constexpr int kExitError = 1, kExitUsage = 2, kExitConfig = 2, kExitNumerical = 3, kExitGradient = 4;

/// How `flexloc` reports an exception: the message main() prints after "flexloc: " (e.g.
/// "numerical failure [closed_loop_unstable]: ...") and the exit code.
struct ErrorReport {
    int exit_code = kExitError;
    std::string message;
};
ErrorReport report_error(const std::exception& e);

/// "name1 = v1, name2 = v2" with 6 significant digits: design points in logs.
std::string join_x(const std::vector<std::string>& names, const Vec& x);

struct Options {
    std::string executable;
    std::string config;
    std::string plugin_name;  ///< `plugins NAME`: show only this plugin (empty: all)
    std::vector<std::string> overrides;
    std::string x;
    std::string output;
    bool json = false;
    bool tables = false;
    double step = 0.0;
    double tolerance = 1e-6;
    unsigned seed = 1;      ///< --seed: random start points (multi-start, --start-search, compare --starts)
    int start_search = 0;   ///< --start-search N: up to N random draws for a feasible start
};

int cmd_plugins(const Options& opt);
int cmd_validate(const Options& opt);
int cmd_eval(const Options& opt);
int cmd_run(const Options& opt);
int cmd_check_gradient(const Options& opt);
int cmd_modes(const Options& opt);

/// flexloc compare: several optimizers on one case from the same start points (cmd_compare.cpp).
struct CompareOptions {
    std::string optimizers;  ///< "mfd,ipopt,nlopt:LD_SLSQP,..."
    std::string global;      ///< --global: optimizers run once, with the locals' mean evaluation count as budget
    int global_budget = 0;   ///< --global-budget: their max_evaluations (0: the mean total f evals of the locals)
    double reach_tolerance = 1e-3;  ///< a run "reaches" the best when J <= J_best (1 + tol)
    int starts = 1;
    bool quiet = false;
    int jobs = 1;  ///< threads; 1 by default so that the runs' wall times compare
    bool no_plots = false;
};
int cmd_compare(const Options& opt, const CompareOptions& copt);

}  // namespace flexloc::cli
