// flexloc commands for design studies: sweep, plot, study, simulate, and the multi-start and
// plotting additions to `run`. Registered on the CLI app by main.cpp with two calls, so the
// command files stay independent of commands.cpp.
#pragma once

#include "cli/commands.hpp"

#include <CLI/CLI.hpp>

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace flexloc::cli {

struct StudyOptions {
    std::vector<std::string> grid;   ///< sweep --grid NAME=START:STOP:COUNT
    std::vector<std::string> vary;   ///< study --vary KEY=V1,V2,...
    int jobs = 0;                    ///< threads per process; 0 = all cores
    bool resume = false;
    bool force = false;              ///< sweep --force: discard an interrupted sweep's journal
    bool no_plots = false;
    bool quiet = false;              ///< no progress output
    std::string run_dir;             ///< sweep --run DIR: optimizer path on the plots
    std::string directory;           ///< plot DIR, simulate RUN_DIR
    int starts = 0;                  ///< run --starts K
    double duration = 0.0;           ///< simulate: impulse-response length [s] (0: from the slowest mode)
    int samples = 0;                 ///< simulate: time samples (0: automatic)
};

/// Adds sweep, plot, study, simulate and the run options to `app`.
void register_study_commands(CLI::App& app, Options& opt, StudyOptions& sopt);

/// Runs the parsed command when it is one of ours (sweep, plot, study, simulate, or run with
/// plots/multi-start); returns nullopt for the other commands.
std::optional<int> dispatch_study_commands(const CLI::App& app, const Options& opt, const StudyOptions& sopt);

/// Runs a command that distributes work: MPI starts here (engine::Cluster::instance(), only for
/// these commands) and is finalized when the command returns or throws.
int with_cluster(const std::function<int()>& command);

int cmd_sweep(const Options& opt, const StudyOptions& sopt);
int cmd_plot(const Options& opt, const StudyOptions& sopt);
int cmd_study(const Options& opt, const StudyOptions& sopt);
int cmd_simulate(const Options& opt, const StudyOptions& sopt);
int cmd_multistart(const Options& opt, const StudyOptions& sopt);

/// Draws the plots of a run/sweep/study/simulate directory with scripts/plots/flexloc_plot.py
/// (matplotlib). Returns false, after a warning, when python3 or matplotlib is missing or the
/// script fails: the data are written either way.
bool draw_plots(const std::string& executable, const std::string& dir, const std::vector<std::string>& extra_args = {});

/// For a command that reads the results in `dir` (plot, simulate RUN_DIR): an Error when the
/// directory says it is incomplete or its config.toml is not its results' config; a warning when
/// it says nothing (no status.json: an older flexloc wrote it).
void require_complete_results(const std::filesystem::path& dir, const std::string& command);

/// The run directory `flexloc run` writes to for these options.
std::string run_directory(const Options& opt);

}  // namespace flexloc::cli
