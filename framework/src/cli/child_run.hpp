// One `flexloc run` in a child process, for multi-starts and studies: the child writes exactly
// the run directory a single run writes, and an optimizer's state never crosses runs or threads.
#pragma once

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace flexloc::cli {

/// Runs `executable run CONFIG ARGS... -o RUN_DIR --json` and returns one JSON object: status
/// "ok" with x, J, J0, iterations, converged, closed_loop_stable, f_evals, g_evals, wall_s,
/// stop_reason, max_violation, feasible, element_counts_unchanged from result.json, or status
/// "failed" with the child's last stderr line as message. stderr is kept in RUN_DIR/run.log.
nlohmann::json run_in_child(const std::string& executable, const std::string& config, const std::vector<std::string>& args,
                            const std::string& run_dir, bool plots);

std::string shell_quote(const std::string& s);

}  // namespace flexloc::cli
