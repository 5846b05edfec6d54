// Hostile input that once crashed, wrapped silently or ran out of memory (issue 14): each case now
// ends in one message naming what is wrong, and the exit code of its class.
#include "cli_runner.hpp"
#include "engine/files.hpp"
#include "small_filesystem.hpp"

#include <fmt/format.h>

#include <gtest/gtest.h>

#include <chrono>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <thread>
#include <vector>
#include <fcntl.h>
#include <sys/mount.h>
#include <sys/wait.h>
#include <unistd.h>

using flexloc::e2e::CliResult;
using flexloc::e2e::fresh_dir;
using flexloc::e2e::run_cli;

namespace {

namespace fs = std::filesystem;

const std::string kPlate = "configs/thesis/plate_pzt_6_4.toml";
const std::string kBeam = "configs/thesis/beam_6_1.toml";
const std::string kBeamFe = "configs/thesis/beam_6_1_fem.toml";

// Virtual memory capped at 4 GB: a command that tried to build one of the size bombs below would
// end in std::bad_alloc here instead of being refused from its config.
const std::string kMemoryCap = "ulimit -v 4000000 && ";

void expect_failure(const CliResult& r, int code, std::initializer_list<std::string> parts) {
    EXPECT_EQ(r.exit_code, code) << r.err;
    for (const std::string& p : parts) EXPECT_NE(r.err.find(p), std::string::npos) << "missing '" << p << "' in: " << r.err;
    for (const char* never : {"bad_alloc", "terminate", "stoll", "stoi"})
        EXPECT_EQ(r.err.find(never), std::string::npos) << r.err;
}

std::string read_source(const std::string& relative) {
    std::ifstream in(std::string(FLEXLOC_SOURCE_DIR) + "/" + relative, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::string write_config(const std::string& name, const std::string& text) {
    const fs::path path = fs::path(FLEXLOC_BINARY_DIR) / "tests" / "reliability" / name;
    fs::create_directories(path.parent_path());
    std::ofstream(path, std::ios::binary) << text;
    return path.string();
}

// --- item 1: a truncated plugin library --------------------------------------------------------

TEST(Reliability, TruncatedPluginLibraryIsSkippedWithItsName) {
    const std::string library = std::string(FLEXLOC_BINARY_DIR) + "/lib/flexloc/plugins/libflexloc_beam_modal.so";
    std::ifstream in(library, std::ios::binary);
    const std::vector<char> bytes{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
    ASSERT_GT(bytes.size(), 20000u);
    for (std::size_t size : {1000, 4096, 5000, 20000}) {
        const fs::path dir = fresh_dir("reliability", "truncated_" + std::to_string(size));
        fs::create_directories(dir);
        std::ofstream(dir / "libx.so", std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(size));
        ::setenv("FLEXLOC_PLUGIN_PATH", dir.c_str(), 1);
        const CliResult validate = run_cli("validate " + kBeam);
        const CliResult plugins = run_cli("plugins");
        ::unsetenv("FLEXLOC_PLUGIN_PATH");
        EXPECT_EQ(validate.exit_code, 0) << size << ": " << validate.err;  // was SIGBUS
        EXPECT_NE(validate.out.find("valid"), std::string::npos);
        EXPECT_EQ(plugins.exit_code, 0) << plugins.err;
        EXPECT_NE(plugins.err.find((dir / "libx.so").string()), std::string::npos) << plugins.err;
        EXPECT_NE(plugins.err.find("truncated"), std::string::npos) << plugins.err;
    }
}

// --- item 2: integers beyond 32 bits -----------------------------------------------------------

TEST(Reliability, IntegersBeyond32BitsAreRefusedNotWrapped) {
    // 2^32 + 6 once acted as 6, 2^31 as 1 (or -2^31 modes), 2^32 + 10 modes as 10.
    for (const char* value : {"4294967302", "2147483648"})
        expect_failure(run_cli("validate " + kPlate + " --set structure.elements_x=" + value), 2,
                       {"structure.elements_x", value, "out of range"});
    for (const char* value : {"4294967306", "2147483648"}) {
        const CliResult r = run_cli("validate " + kPlate + " --set structure.modes=" + value);
        expect_failure(r, 2, {"structure.modes", value});
        EXPECT_EQ(r.err.find("-2147483648"), std::string::npos) << r.err;
    }
    expect_failure(run_cli("validate " + kBeam + " --set structure.modes=4294967306"), 2,
                   {"structure.modes", "4294967306 is out of range: must be <= 200"});
    // A real that is a whole number is accepted as an integer only inside the 64-bit range.
    expect_failure(run_cli("validate " + kBeam + " --set structure.modes=1e20"), 2,
                   {"structure.modes", "beyond the 64-bit integer range"});
    expect_failure(run_cli("validate " + kBeam + " --set optimizer.max_iterations=9223372036854775807"), 2,
                   {"optimizer.max_iterations", "9223372036854775807", "32-bit"});
}

// --- item 3: models too large to build ---------------------------------------------------------

TEST(Reliability, SizeBombsAreRefusedFromTheConfig) {
    expect_failure(run_cli("validate " + kPlate + " --set structure.elements_x=1000000000", kMemoryCap), 2,
                   {"structure.elements_x", "would need about", "GB", "DOFs"});
    expect_failure(run_cli("validate " + kPlate + " --set structure.elements_x=50000 --set structure.elements_y=50000",
                           kMemoryCap),
                   2, {"structure.elements", "would need about"});
    expect_failure(run_cli("validate " + kBeamFe + " --set structure.elements=1e9", kMemoryCap), 2,
                   {"structure.elements", "would need about"});
    // 2000 point pairs on the plate: 2000 mesh lines each way and 4000 design variables.
    std::string text = read_source(kPlate);
    text = text.substr(0, text.find("[[actuator]]"));
    for (int i = 0; i < 2000; ++i)
        text += "[[actuator]]\nx = " + std::to_string(0.0013 + 0.0011 * i) + "\ny = " + std::to_string(0.002 + 0.0011 * i) +
                "\n";
    const std::string rest = read_source(kPlate);
    text += rest.substr(rest.find("[[disturbance]]"));
    text = text.substr(0, text.find("[[constraints]]"));
    expect_failure(run_cli("validate " + write_config("pairs_2000.toml", text), kMemoryCap), 2,
                   {"actuator", "2000 [[actuator]] entries", "would need about"});
    // An endless "file".
    expect_failure(run_cli("validate /dev/zero", kMemoryCap), 2, {"/dev/zero", "larger than 1 MiB"});
}

TEST(Reliability, TheThesisCasesStillFitUnderTheCap) {
    for (const std::string& config : {kPlate, kBeam, kBeamFe, std::string("configs/thesis/plate_2pzt_6_5.toml")}) {
        const CliResult r = run_cli("validate " + config, kMemoryCap);
        EXPECT_EQ(r.exit_code, 0) << config << ": " << r.err;
    }
}

// --- item 7: messages that contradicted themselves or named nothing ----------------------------

TEST(Reliability, ExtremeValuesNameTheirCondition) {
    // EI = 1e300: stable by sign, but within the roundoff margin of a closed loop of that scale.
    const CliResult stiff = run_cli("eval " + kBeam + " --set structure.EI=1e300");
    EXPECT_EQ(stiff.exit_code, 3) << stiff.err;
    EXPECT_EQ(stiff.err.find(">= 0"), std::string::npos) << "a negative abscissa printed as >= 0: " << stiff.err;
    // An underflowing modulus and an overflowing coupling: a named numerical condition, exit 3.
    for (const char* set : {"structure.E=1e-300", "actuator[1].e31=1e300"}) {
        const CliResult r = run_cli("eval " + kPlate + " --set " + set);
        EXPECT_EQ(r.exit_code, 3) << set << ": " << r.err;
        EXPECT_NE(r.err.find("numerical failure ["), std::string::npos) << r.err;
        EXPECT_NE(r.err.find("out of scale"), std::string::npos) << r.err;
    }
}

TEST(Reliability, DesignPointAndOptionValuesAreChecked) {
    expect_failure(run_cli("eval " + kBeam + " --x 1e400,0.5"), 2, {"--x", "1e400", "beyond the range of a double"});
    expect_failure(run_cli("eval " + kBeam + " --x ''"), 2, {"--x", "empty"});
    const fs::path dir = fresh_dir("reliability", "empty_output");
    expect_failure(run_cli("run " + kBeam + " -o ''"), 2, {"--output", "empty"});
    expect_failure(run_cli("eval " + kBeam + " --set weights.error=-1"), 2, {"weights.error", "negative"});
}

// --- item 4: write errors ----------------------------------------------------------------------

std::vector<fs::path> temporary_files(const fs::path& dir) {
    std::vector<fs::path> found;
    std::error_code ec;
    for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::recursive_directory_iterator(); it.increment(ec))
        if (it->path().extension() == ".tmp") found.push_back(it->path());
    return found;
}

nlohmann::json read_json(const fs::path& path) {
    std::ifstream in(path);
    return nlohmann::json::parse(in);
}

std::string read_text(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::size_t count_lines(const fs::path& path) {
    std::ifstream in(path);
    std::size_t n = 0;
    for (std::string line; std::getline(in, line);) ++n;
    return n;
}

TEST(Reliability, RunOnAFullDiskFailsWithTheReasonAndLeavesNoTemporaryFile) {
    // A run writes status.json, config.toml, history.csv, start.mat (3 pages), result.json,
    // optimum.mat (3 pages) and status.json again: with too few free pages one of them does not fit.
    int failures = 0;
    bool succeeded = false;
    for (std::size_t free_pages = 0; free_pages <= 24 && !succeeded; ++free_pages) {
        const fs::path disk = fresh_dir("reliability", "full_disk_" + std::to_string(free_pages));
        const std::string why = flexloc::testing::mount_tmpfs_with_free_pages(disk, free_pages);
        ASSERT_EQ(why, "") << "this test needs a small tmpfs (root, or unprivileged user namespaces)";
        const fs::path out = disk / "out";
        const CliResult r = run_cli("run " + kBeam + " --no-plots -o '" + out.string() + "'");
        EXPECT_EQ(temporary_files(disk), std::vector<fs::path>()) << free_pages << " free pages";
        if (r.exit_code == 0) {
            succeeded = true;
            const nlohmann::json result = read_json(out / "result.json");
            EXPECT_EQ(count_lines(out / "history.csv"), result["iterations"].get<std::size_t>() + 2);  // header, start
            EXPECT_EQ(read_json(out / "status.json")["state"], "complete");
        } else {
            ++failures;
            expect_failure(r, 1, {"cannot write", "No space left on device"});
            if (fs::exists(out / "status.json")) {
                EXPECT_NE(read_json(out / "status.json")["state"], "complete") << free_pages << " free pages";
            }
        }
        ::umount2(disk.c_str(), MNT_DETACH);
    }
    EXPECT_TRUE(succeeded) << "the run never fitted";
    EXPECT_GE(failures, 4) << "each of the five files should have failed once";
}

TEST(Reliability, FullStandardOutputIsAnError) {
    const CliResult r = run_cli("eval " + kBeam + " --json > /dev/full");
    expect_failure(r, 1, {"cannot write to standard output", "No space left on device"});
}

// --- item 5: interrupted reruns ----------------------------------------------------------------

// Starts `flexloc <args>` (from the source directory, output discarded) and returns its pid.
pid_t start_cli(const std::vector<std::string>& args) {
    const pid_t pid = ::fork();
    if (pid == 0) {
        if (::chdir(FLEXLOC_SOURCE_DIR) != 0) ::_exit(127);
        const int null = ::open("/dev/null", O_WRONLY);
        ::dup2(null, 1);
        ::dup2(null, 2);
        std::vector<char*> argv = {const_cast<char*>(FLEXLOC_CLI)};
        for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
        argv.push_back(nullptr);
        ::execv(FLEXLOC_CLI, argv.data());
        ::_exit(127);
    }
    return pid;
}

// Waits until `dir`/status.json says "running" with a config hash other than `old_hash` and
// `dir`/config.toml is that new config, then kills the command with SIGKILL. False if it ended
// first or did not get there within a minute.
bool kill_while_running(pid_t pid, const fs::path& dir, const std::string& old_hash) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    bool seen = false;
    while (!seen && std::chrono::steady_clock::now() < deadline) {
        int status = 0;
        if (::waitpid(pid, &status, WNOHANG) == pid) return false;
        try {
            if (fs::exists(dir / "status.json")) {
                const nlohmann::json s = read_json(dir / "status.json");
                seen = s["state"] == "running" && s["config_hash"] != old_hash &&
                       fmt::format("{:016x}", flexloc::engine::content_hash(read_text(dir / "config.toml"))) ==
                           s["config_hash"].get<std::string>();
            }
        } catch (const std::exception&) {
            // read while a file was being replaced: try again
        }
        if (!seen) std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    ::kill(pid, SIGKILL);
    int status = 0;
    ::waitpid(pid, &status, 0);
    return seen && WIFSIGNALED(status);
}

TEST(Reliability, KilledRerunLeavesADirectoryThatSaysItIsIncomplete) {
    const fs::path dir = fresh_dir("reliability", "rerun");
    ASSERT_EQ(run_cli("run " + kBeam + " --no-plots -o '" + dir.string() + "'").exit_code, 0);
    const nlohmann::json first = read_json(dir / "status.json");
    EXPECT_EQ(first["state"], "complete");
    EXPECT_EQ(first["command"], "run");
    EXPECT_EQ(run_cli("plot '" + dir.string() + "'", "FLEXLOC_PLOT_SCRIPT=/bin/true ").exit_code, 0);

    // A rerun of another case (a finer plate mesh: seconds per run) killed after its history began.
    const pid_t pid = start_cli({"run", "configs/thesis/plate_2pzt_6_5.toml", "--set", "structure.elements_x=18", "--set",
                                 "structure.elements_y=18", "--no-plots", "-o", dir.string()});
    ASSERT_TRUE(kill_while_running(pid, dir, first["config_hash"]));
    // The old result.json is still there beside the new config.toml, but the directory says so.
    EXPECT_NE(read_text(dir / "config.toml").find("elements_x = 18"), std::string::npos);
    EXPECT_TRUE(fs::exists(dir / "result.json"));
    EXPECT_EQ(read_json(dir / "status.json")["state"], "running");
    expect_failure(run_cli("plot '" + dir.string() + "'", "FLEXLOC_PLOT_SCRIPT=/bin/true "), 1,
                   {"is incomplete", "flexloc run", "has not finished"});
    expect_failure(run_cli("simulate '" + dir.string() + "' --no-plots -o '" + (dir.string() + "_sim") + "'"), 1,
                   {"simulate:", "is incomplete"});

    // A hand-edited config.toml of a complete directory is stale.
    ASSERT_EQ(run_cli("run " + kBeam + " --no-plots -o '" + dir.string() + "'").exit_code, 0);
    EXPECT_EQ(run_cli("plot '" + dir.string() + "'", "FLEXLOC_PLOT_SCRIPT=/bin/true ").exit_code, 0);
    std::ofstream(dir / "config.toml", std::ios::app) << "# edited\n";
    expect_failure(run_cli("plot '" + dir.string() + "'", "FLEXLOC_PLOT_SCRIPT=/bin/true "), 1,
                   {"is stale", "config.toml"});
}

TEST(Reliability, KilledSweepRerunIsNotPlotted) {
    const fs::path dir = fresh_dir("reliability", "sweep_rerun");
    const std::string small = "sweep " + kBeam + " --grid x1=0.1:0.9:5 --grid x2=0.1:0.9:5 -q --no-plots -o '" + dir.string() + "'";
    ASSERT_EQ(run_cli(small).exit_code, 0);
    const nlohmann::json first = read_json(dir / "status.json");
    EXPECT_EQ(first["state"], "complete");
    EXPECT_EQ(first["command"], "sweep");
    // Another config over a grid of 40000 points (tens of seconds), killed once it journals.
    const pid_t pid = start_cli({"sweep", kBeam, "--set", "controller.alpha=30", "--grid", "x1=0.05:0.95:200", "--grid",
                                 "x2=0.05:0.95:200", "-q", "--no-plots", "-o", dir.string()});
    ASSERT_TRUE(kill_while_running(pid, dir, first["config_hash"]));
    EXPECT_TRUE(fs::exists(dir / "sweep.csv"));  // the first sweep's table, stale now
    expect_failure(run_cli("plot '" + dir.string() + "'", "FLEXLOC_PLOT_SCRIPT=/bin/true "), 1,
                   {"is incomplete", "flexloc sweep", "--resume"});
    // Run to the end, the directory is complete again.
    ASSERT_EQ(run_cli(small + " --force").exit_code, 0);
    EXPECT_EQ(read_json(dir / "status.json")["state"], "complete");
    EXPECT_EQ(run_cli("plot '" + dir.string() + "'", "FLEXLOC_PLOT_SCRIPT=/bin/true ").exit_code, 0);
}

}  // namespace

// No silent wrong model: a patch line 2.4e-7 m from the disturbance line made plate_fe build a
// degenerate element and report J = 0.0129 where J is 6.12 (found by the 32-start compare on
// plate_2pzt_6_5, docs/global_search.md); now it is a named numerical failure (exit 3).
TEST(Reliability, NearlyCoincidingMeshLinesAreRefusedNotAWrongJ) {
    const std::string plate65 = std::string(FLEXLOC_SOURCE_DIR) + "/configs/thesis/plate_2pzt_6_5.toml";
    expect_failure(run_cli("eval " + plate65 + " --x 1.8174017525299124,1.722819134843672,0.30944779185570687,1.0799997626017934"),
                   3, {"degenerate_element", "pair2 and d1", "apart"});
    // Just outside the refused band (gaps 5e-4 and 1e-3 m, one mesh) J is smooth, not drifting.
    const CliResult near = run_cli("eval " + plate65 + " --x 1.8174,1.7228,0.3094,1.0795 --json");
    const CliResult farther = run_cli("eval " + plate65 + " --x 1.8174,1.7228,0.3094,1.079 --json");
    ASSERT_EQ(near.exit_code, 0) << near.err;
    ASSERT_EQ(farther.exit_code, 0) << farther.err;
    const double a = near.json()["J"].get<double>(), b = farther.json()["J"].get<double>();
    EXPECT_LT(std::abs(a - b), 1e-3 * b) << a << " vs " << b;
}

// COBYLA's linear models broke down after a J = +inf point on plate_2pzt_6_5 (start 20 of the
// 32-start compare in docs/global_search.md) and it proposed a NaN design, which failed the run;
// now the run stops there with its best feasible point and says why.
TEST(Reliability, CobylaProposingANonFiniteDesignEndsTheRunWithItsBestPoint) {
    const fs::path out = fresh_dir("reliability", "cobyla_nan");
    const CliResult r = run_cli("run " + std::string(FLEXLOC_SOURCE_DIR) +
                                "/configs/thesis/plate_2pzt_6_5.toml --no-plots --set optimizer.plugin=nlopt "
                                "--set optimizer.algorithm=LN_COBYLA "
                                "--x 1.9412661745133948,0.713296591768662,1.822848327091809,1.102053370145605 -o '" +
                                out.string() + "'");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const nlohmann::json result = read_json(out / "result.json");
    EXPECT_NE(result["stop_reason"].get<std::string>().find("proposed a non-finite design"), std::string::npos)
        << result["stop_reason"];
    EXPECT_LT(result["J"].get<double>(), result["J0"].get<double>());
    for (const auto& v : result["x"]) EXPECT_TRUE(std::isfinite(v.get<double>()));
}
