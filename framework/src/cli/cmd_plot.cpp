// flexloc plot DIR, and the plotting every run/sweep/study/simulate does after writing its data.
//
// The plots are drawn by scripts/plots/flexloc_plot.py (matplotlib). The script is found, in
// order, at $FLEXLOC_PLOT_SCRIPT, at <binary>/../share/flexloc/plots/ (an installed flexloc), in
// the source tree this binary was built from (FLEXLOC_SOURCE_DIR, compiled in), and at
// <binary>/../../scripts/plots/ (build/bin/flexloc in a source checkout). The interpreter is
// $FLEXLOC_PYTHON, else /usr/bin/python3 (where Debian's python3-matplotlib is), else python3.
#include "cli/studies.hpp"

#include "engine/cluster.hpp"
#include "engine/files.hpp"
#include "engine/process.hpp"

#include "flexloc/errors.hpp"

#include <fmt/format.h>

#include <csignal>
#include <cstdlib>
#include <filesystem>

namespace flexloc::cli {

namespace fs = std::filesystem;

namespace {

fs::path plot_script(const std::string& executable) {
    if (const char* env = std::getenv("FLEXLOC_PLOT_SCRIPT"); env && *env) return env;
    std::error_code ec;
    fs::path exe = fs::canonical(executable, ec);
    if (ec) exe = fs::read_symlink("/proc/self/exe", ec);  // argv[0] found through PATH
    // An installed flexloc: <prefix>/bin/flexloc and <prefix>/share/flexloc/plots/ (cmake --install).
    const fs::path installed = exe.parent_path().parent_path() / "share" / "flexloc" / "plots" / "flexloc_plot.py";
    if (!ec && fs::exists(installed)) return installed;
    const fs::path relative = fs::path("scripts") / "plots" / "flexloc_plot.py";
#ifdef FLEXLOC_SOURCE_DIR
    if (fs::exists(fs::path(FLEXLOC_SOURCE_DIR) / relative)) return fs::path(FLEXLOC_SOURCE_DIR) / relative;
#endif
    if (!ec && fs::exists(exe.parent_path().parent_path().parent_path() / relative))
        return exe.parent_path().parent_path().parent_path() / relative;
    return {};
}

// Debian's python3-matplotlib belongs to /usr/bin/python3; a python3 earlier on PATH (pyenv,
// venv) often lacks it. $FLEXLOC_PYTHON overrides.
std::string python_interpreter() {
    if (const char* env = std::getenv("FLEXLOC_PYTHON"); env && *env) return env;
    if (fs::exists("/usr/bin/python3")) return "/usr/bin/python3";
    return "python3";
}

}  // namespace

void require_complete_results(const fs::path& dir, const std::string& command) {
    const engine::ResultDirectoryCheck check = engine::check_result_directory(dir);
    if (!check.has_status)
        fmt::print(stderr, "warning: {}: {}\n", command, check.problem);
    else if (!check.complete)
        throw Error(fmt::format("{}: {}; run the command again (a sweep: with --resume)", command, check.problem));
}

bool draw_plots(const std::string& executable, const std::string& dir, const std::vector<std::string>& extra_args) {
    const fs::path script = plot_script(executable);
    if (script.empty()) {
        fmt::print(stderr, "warning: plots skipped: scripts/plots/flexloc_plot.py not found (set FLEXLOC_PLOT_SCRIPT)\n");
        return false;
    }
    // No shell: the interpreter gets the script, the directory and the extra arguments as given.
    // Its stderr stays ours, so a matplotlib error shows above the warning.
    std::vector<std::string> argv = {python_interpreter(), script.string(), dir};
    argv.insert(argv.end(), extra_args.begin(), extra_args.end());
    const engine::ProgramExit exit = engine::run_program(argv);
    if (exit.ok()) return true;
    // Ctrl-C reaches the whole foreground group: flexloc itself then ends by SIGINT (default
    // disposition, the shell's 130). When only the plot script was interrupted (it exits 130 on
    // SIGINT, or dies by it), that is an interruption, not a missing package.
    if (exit.started && (exit.exit_code == 130 || exit.signal == SIGINT)) {
        fmt::print(stderr, "warning: plotting {} interrupted; the data are written (`flexloc plot {}` draws them)\n", dir, dir);
        return false;
    }
    if (!exit.started)
        fmt::print(stderr, "warning: plots skipped: cannot start {} ({}); the data are written. Needs python3-matplotlib.\n",
                   argv[0], exit.error);
    else if (exit.signal != 0)
        fmt::print(stderr, "warning: plotting {} failed (signal {}); the data are written. Needs python3-matplotlib.\n", dir,
                   exit.signal);
    else
        fmt::print(stderr, "warning: plotting {} failed (exit {}); the data are written. Needs python3-matplotlib.\n", dir,
                   exit.exit_code);
    return false;
}

int cmd_plot(const Options& opt, const StudyOptions& sopt) {
    const fs::path dir = sopt.directory;
    if (!fs::is_directory(dir)) throw Error(fmt::format("plot: {} is not a directory", dir.string()));
    require_complete_results(dir, "plot");
    const bool known = fs::exists(dir / "sweep.csv") || fs::exists(dir / "history.csv") || fs::exists(dir / "study.csv") ||
                       fs::exists(dir / "impulse.csv") || fs::exists(dir / "summary.csv");
    if (!known)
        throw Error(fmt::format("plot: {} holds no flexloc results (expected sweep.csv, history.csv, study.csv, summary.csv "
                                "or impulse.csv)",
                                dir.string()));
    std::vector<std::string> extra;
    if (!sopt.run_dir.empty()) extra = {"--run", sopt.run_dir};
    if (!draw_plots(opt.executable, dir.string(), extra)) return kExitError;
    fmt::print("plots redrawn in {}\n", dir.string());
    return 0;
}

}  // namespace flexloc::cli
