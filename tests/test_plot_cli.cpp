// `flexloc plot`: an interrupted plot script is reported as an interruption, not as a missing
// python3-matplotlib. The interpreter is replaced ($FLEXLOC_PYTHON) by a shell script that ends the
// way an interrupted flexloc_plot.py does: exit 130, or death by SIGINT.
#include "cli_runner.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

namespace flexloc::e2e {
namespace {

CliResult plot_with_interpreter(const std::string& name, const std::string& body) {
    const std::filesystem::path dir = fresh_dir("plot_cli", name);
    std::filesystem::create_directories(dir);
    std::ofstream(dir / "history.csv") << "iteration,J\n0,1\n";
    const std::filesystem::path interpreter = dir / "fake_python.sh";
    std::ofstream(interpreter) << "#!/bin/sh\n" << body << "\n";
    std::filesystem::permissions(interpreter, std::filesystem::perms::owner_all);
    ::setenv("FLEXLOC_PYTHON", interpreter.string().c_str(), 1);  // inherited by the flexloc that popen starts
    CliResult r = run_cli("plot '" + dir.string() + "'");
    ::unsetenv("FLEXLOC_PYTHON");
    return r;
}

TEST(PlotCli, ScriptExit130IsAnInterruption) {
    const CliResult r = plot_with_interpreter("exit130", "exit 130");
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("interrupted"), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("matplotlib"), std::string::npos) << r.err;
}

TEST(PlotCli, ScriptKilledBySigintIsAnInterruption) {
    const CliResult r = plot_with_interpreter("sigint", "kill -INT $$\nsleep 5");
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("interrupted"), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("matplotlib"), std::string::npos) << r.err;
}

TEST(PlotCli, OtherScriptFailureStillNamesMatplotlib) {
    const CliResult r = plot_with_interpreter("exit1", "exit 1");
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("python3-matplotlib"), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("interrupted"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace flexloc::e2e
