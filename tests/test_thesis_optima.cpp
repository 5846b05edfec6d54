// The optimal locations of Sec. 6.1 (Figs. 6.3, 6.18, 6.20-6.27) through `flexloc run`.
#include "cli_runner.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>

using flexloc::e2e::run_cli;

namespace {

struct Expected {
    const char* config;
    double x1, x2;     // sorted optimum the thesis reports (L = 1)
    double tolerance;  // the thesis prints the optimum to two digits
};

class ThesisOptimum : public ::testing::TestWithParam<Expected> {};

}  // namespace

TEST_P(ThesisOptimum, RunEndsWhereTheThesisSays) {
    const Expected e = GetParam();
    const std::string dir = std::string(FLEXLOC_BINARY_DIR) + "/tests/runs/" + std::filesystem::path(e.config).stem().string();
    std::filesystem::remove_all(dir);
    const auto r = run_cli(std::string("run ") + e.config + " -o " + dir + " --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = r.json();
    std::vector<double> x = j["x"].get<std::vector<double>>();
    std::sort(x.begin(), x.end());
    EXPECT_NEAR(x[0], e.x1, e.tolerance) << e.config;
    EXPECT_NEAR(x[1], e.x2, e.tolerance) << e.config;
    EXPECT_TRUE(j["converged"].get<bool>()) << j["stop_reason"];
    EXPECT_TRUE(j["closed_loop_stable"].get<bool>());
    EXPECT_LT(j["J"].get<double>(), j["J0"].get<double>());
    // The run directory holds the resolved config, the history and the result.
    for (const char* f : {"config.toml", "history.csv", "result.json"}) EXPECT_TRUE(std::filesystem::exists(dir + "/" + f)) << f;
    std::ifstream history(dir + "/history.csv");
    std::string header;
    std::getline(history, header);
    EXPECT_EQ(header, "iteration,pair1.x,pair2.x,J,gradient_norm,step,f_evals,g_evals");
    int lines = 0;
    for (std::string line; std::getline(history, line);) ++lines;
    EXPECT_EQ(lines, j["iterations"].get<int>() + 1);  // iteration 0 is the start point
    // The resolved config reproduces the run's start point.
    const auto v = run_cli("validate " + dir + "/config.toml --json");
    ASSERT_EQ(v.exit_code, 0) << v.err;
    EXPECT_EQ(v.json()["x0"], j["x0"]);
}

INSTANTIATE_TEST_SUITE_P(
    Section61, ThesisOptimum,
    ::testing::Values(Expected{"configs/thesis/beam_6_1.toml", 0.35, 0.35, 0.005},              // 6.1.1, Fig. 6.3
                      Expected{"configs/thesis/beam_6_1_3_bandpass.toml", 0.25, 0.25, 0.005},   // 6.1.3, Fig. 6.18
                      Expected{"configs/thesis/beam_6_1_4_case2.toml", 0.35, 0.35, 0.005},      // 6.1.4, Fig. 6.22
                      Expected{"configs/thesis/beam_6_1_4_case3.toml", 0.45, 0.45, 0.005},      // Fig. 6.24
                      Expected{"configs/thesis/beam_6_1_4_case4.toml", 0.25, 0.25, 0.005}),     // Fig. 6.26
    [](const auto& info) { return std::filesystem::path(info.param.config).stem().string(); });

TEST(ThesisOptimumCase1, PairsGoToTheDisturbances) {
    // 6.1.4 case 1 (Fig. 6.20): "the optimal locations ... converge to locations where the
    // disturbance inputs act" (0.35 L and 0.45 L). The figure shows them near, not on, those points:
    // each pair also serves the other disturbance, so we accept 0.02 L.
    const auto r = run_cli("run configs/thesis/beam_6_1_4_case1.toml -o " + std::string(FLEXLOC_BINARY_DIR) + "/tests/runs/case1 --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    std::vector<double> x = r.json()["x"].get<std::vector<double>>();
    std::sort(x.begin(), x.end());
    EXPECT_NEAR(x[0], 0.35, 0.02);
    EXPECT_NEAR(x[1], 0.45, 0.02);
}

TEST(ThesisOptimumHiramoto, DiffersFromTheImprovedController) {
    // Figs. 6.7-6.8: Hiramoto's formulation (no damping, no weights) ends elsewhere than (0.35, 0.35).
    const auto r = run_cli("run configs/thesis/beam_6_1_hiramoto.toml -o " + std::string(FLEXLOC_BINARY_DIR) + "/tests/runs/hiramoto --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    std::vector<double> x = r.json()["x"].get<std::vector<double>>();
    std::sort(x.begin(), x.end());
    EXPECT_GT(std::abs(x[0] - 0.35) + std::abs(x[1] - 0.35), 0.05);
    EXPECT_TRUE(r.json()["closed_loop_stable"].get<bool>());
}
