// The host checks what plugins return (engine/plugin_contract.hpp, close_loop's rules): a
// controller that breaks the contract is reported by name and rule with exit 1 (shape) or 3
// (non-finite value), never a crash or a silently missing gradient.
#include "cli_runner.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <string>

using flexloc::e2e::run_cli;

namespace {

// beam_6_1 (beam_modal, 2 pairs) with the contract-breaking fixture controller in `mode`.
std::string config_with(const std::string& mode) {
    std::ifstream in(std::string(FLEXLOC_SOURCE_DIR) + "/configs/thesis/beam_6_1.toml");
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const std::string from = "plugin = \"coprime_improved\"\nalpha = 100.0\nbeta = 1.02\n";
    const size_t at = text.find(from);
    EXPECT_NE(at, std::string::npos);
    text.replace(at, from.size(), "plugin = \"fixture_broken_controller\"\nmode = \"" + mode + "\"\n");
    const std::string path = std::string(FLEXLOC_BINARY_DIR) + "/tests/contract_" + mode + ".toml";
    std::ofstream(path) << text;
    return path;
}

class PluginContract : public ::testing::Test {
protected:
    void SetUp() override {
        const std::string dir = std::string(FLEXLOC_BINARY_DIR) + "/tests/fixtures/contract";
        ::setenv("FLEXLOC_PLUGIN_PATH", dir.c_str(), 1);
    }
};

void expect_reported(const flexloc::e2e::CliResult& r, int code, std::initializer_list<std::string> parts) {
    EXPECT_EQ(r.exit_code, code) << r.err;
    for (const std::string& p : parts) EXPECT_NE(r.err.find(p), std::string::npos) << "missing '" << p << "' in: " << r.err;
}

}  // namespace

TEST_F(PluginContract, ControllerMatricesWithoutDerivatives) {
    const std::string config = config_with("no_derivatives");
    const std::initializer_list<std::string> parts = {
        "controller plugin 'fixture_broken_controller'", "carry 0/0/0 derivatives", "the generalized plant 2",
        "rule controller_matrices.derivatives"};
    expect_reported(run_cli("eval " + config), 1, parts);
    expect_reported(run_cli("check-gradient " + config), 1, parts);  // was a segfault (exit 139)
    const auto out = flexloc::e2e::fresh_dir("contract", "no_derivatives");
    expect_reported(run_cli("run " + config + " -o " + out.string()), 1, parts);
}

TEST_F(PluginContract, GradientOfTheWrongSize) {
    const std::string config = config_with("short_gradient");
    const std::initializer_list<std::string> parts = {
        "controller plugin 'fixture_broken_controller' broke the plugin contract (rule evaluate.gradient)",
        "the gradient has 1 entries, expected 2"};
    expect_reported(run_cli("eval " + config), 1, parts);
    expect_reported(run_cli("check-gradient " + config), 1, parts);
}

TEST_F(PluginContract, NonFiniteObjective) {
    expect_reported(run_cli("eval " + config_with("nan_objective")), 3,
                    {"plugin_value_not_finite", "controller plugin 'fixture_broken_controller'", "J = nan"});
}

TEST_F(PluginContract, AControllerThatKeepsTheContractPasses) {
    const std::string config = config_with("good");
    const auto eval = run_cli("eval " + config + " --json");
    ASSERT_EQ(eval.exit_code, 0) << eval.err;
    EXPECT_EQ(eval.json()["gradient"].size(), 2u);
    const auto check = run_cli("check-gradient " + config);
    EXPECT_EQ(check.exit_code, 0) << check.out << check.err;
}
