// The host checks what plugins return (engine/plugin_contract.hpp, close_loop's rules): a
// controller that breaks the contract is reported by name and rule with exit 1 (shape) or 3
// (non-finite value), never a crash or a silently missing gradient. And it shows what a plugin
// reports by the plugin's own labels only: its tables, notes and instability hint.
#include "cli_runner.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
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

TEST_F(PluginContract, TablesWithoutOneLabelPerRowAndColumnAreReported) {
    expect_reported(run_cli("eval " + config_with("ragged_table") + " --tables"), 1,
                    {"controller plugin 'fixture_broken_controller' broke the plugin contract (rule evaluate.tables)",
                     "table 'ragged' has 2 x 1 values but 1 row and 1 column labels"});
}

// ---- what the host shows of a plugin's report ------------------------------------------------------

TEST_F(PluginContract, APluginsTableAndNoteReachEvalTextAndJson) {
    const std::string config = config_with("reporting");
    const auto text = run_cli("eval " + config + " --tables");
    ASSERT_EQ(text.exit_code, 0) << text.err;
    for (const char* part : {"note: fixture note: this controller is a fixed low-passed rate feedback", "\nFixture table\n",
                             "first column", "second column", "row a", "row b", "2.500000000", "-3.000000000",
                             "1.000000000e-12"})
        EXPECT_NE(text.out.find(part), std::string::npos) << "missing '" << part << "' in:\n" << text.out;
    // The header and each row in order: the labels, then the values under their columns.
    const size_t header = text.out.find("first column"), a = text.out.find("row a"), b = text.out.find("row b");
    EXPECT_LT(header, a);
    EXPECT_LT(a, b);
    EXPECT_LT(text.out.find("1.000000000", a), text.out.find("-3.000000000", a));

    const auto json = run_cli("eval " + config + " --tables --json");
    ASSERT_EQ(json.exit_code, 0) << json.err;
    const auto j = json.json();
    EXPECT_EQ(j["notes"], nlohmann::json::array({"fixture note: this controller is a fixed low-passed rate feedback"}));
    const auto& t = j["tables"]["fixture_table"];
    EXPECT_EQ(t["title"], "Fixture table");
    EXPECT_EQ(t["columns"], nlohmann::json::array({"first column", "second column"}));
    EXPECT_EQ(t["rows"], nlohmann::json::array({"row a", "row b"}));
    EXPECT_EQ(t["values"], nlohmann::json::array({nlohmann::json::array({1.0, -3.0}), nlohmann::json::array({2.5, 1e-12})}));
    // Without --tables the plugin is not asked for them and the host prints none.
    const auto plain = run_cli("eval " + config + " --json");
    ASSERT_EQ(plain.exit_code, 0) << plain.err;
    EXPECT_FALSE(plain.json().contains("tables"));
    EXPECT_EQ(plain.json()["notes"].size(), 1u);
    // run prints the final evaluation's notes and records them in result.json.
    const auto out = flexloc::e2e::fresh_dir("contract", "reporting");
    const auto run = run_cli("run " + config + " -o " + out.string());
    ASSERT_EQ(run.exit_code, 0) << run.err;
    EXPECT_NE(run.out.find("note: fixture note"), std::string::npos) << run.out;
    std::ifstream result(out / "result.json");
    EXPECT_EQ(nlohmann::json::parse(result)["notes"].size(), 1u);
}

TEST_F(PluginContract, AnUnstableLoopCarriesThePluginsOwnHint) {
    const auto r = run_cli("eval " + config_with("unstable"));
    expect_reported(r, 3, {"[closed_loop_unstable]", "the controller does not stabilize the plant",
                           "controller 'fixture_broken_controller': fixture hint: use mode = good"});
    // A controller's tuning is the plugin's business: the shared SDK routine names no parameter.
    EXPECT_EQ(r.err.find("alpha"), std::string::npos) << r.err;
}

TEST(HostKnowsNoPlugin, NoControllerNameOrTableKeyInTheHost) {
    // In addition to the behavioural tests above: the host (engine, CLI) and the SDK's closed-loop
    // routine carry no controller plugin's name, table keys or parameter names.
    namespace fs = std::filesystem;
    const fs::path src = fs::path(FLEXLOC_SOURCE_DIR) / "framework" / "src";
    std::vector<fs::path> files = {src / "core" / "closed_loop.cpp"};
    for (const char* dir : {"engine", "cli"})
        for (const auto& entry : fs::directory_iterator(src / dir)) files.push_back(entry.path());
    for (const fs::path& file : files) {
        std::ifstream in(file);
        std::stringstream text;
        text << in.rdbuf();
        std::string lower = text.str();
        std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char ch) { return std::tolower(ch); });
        for (const char* word : {"coprime", "lc1_", "care_exact", "larger beta", "smaller alpha"})
            EXPECT_EQ(lower.find(word), std::string::npos) << file << " mentions '" << word << "'";
    }
}
