// `flexloc plugins`: one plugin by name, typed JSON defaults with bounds and units, load
// warnings kept out of the listing, and the weighting plugins.
#include "cli_runner.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

namespace flexloc::e2e {
namespace {

using nlohmann::json;

const json& parameter(const json& plugin, const std::string& name) {
    for (const json& p : plugin.at("parameters"))
        if (p.at("name") == name) return p;
    throw std::runtime_error("no parameter " + name + " in " + plugin.at("name").get<std::string>());
}

TEST(PluginsCli, JsonDefaultsAreTyped) {
    const CliResult r = run_cli("plugins --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const json all = r.json();
    // Every plugin library of the build is listed (the examples' plugins are not in this directory).
    std::size_t libraries = 0;
    for (const auto& entry : std::filesystem::directory_iterator(std::string(FLEXLOC_BINARY_DIR) + "/lib/flexloc/plugins"))
        libraries += entry.path().extension() == ".so";
    ASSERT_GE(libraries, 19u);
    ASSERT_EQ(all.at("plugins").size(), libraries);
    const json* ipopt = nullptr;
    const json* layout_constraint = nullptr;
    const json* coprime = nullptr;
    for (const json& p : all.at("plugins")) {
        if (p.at("name") == "ipopt") ipopt = &p;
        if (p.at("name") == "coprime_exact") coprime = &p;
        for (const json& s : p.at("parameters"))
            if (s.at("name") == "disturbance_positions") layout_constraint = &p;
        for (const json& s : p.at("parameters")) {
            // A required parameter has no default; every other default has its declared type.
            const std::string type = s.at("type");
            const json& d = s.at("default");
            if (s.at("required").get<bool>()) {
                EXPECT_TRUE(d.is_null()) << p.at("name") << "." << s.at("name");
                continue;
            }
            if (type == "real" || type == "integer") {
                EXPECT_TRUE(d.is_number()) << p.at("name") << "." << s.at("name");
            }
            if (type == "integer") {
                EXPECT_TRUE(d.is_number_integer()) << p.at("name") << "." << s.at("name");
            }
            if (type == "boolean") {
                EXPECT_TRUE(d.is_boolean()) << p.at("name") << "." << s.at("name");
            }
            if (type == "string") {
                EXPECT_TRUE(d.is_string()) << p.at("name") << "." << s.at("name");
            }
            if (type == "real_list") {
                EXPECT_TRUE(d.is_array()) << p.at("name") << "." << s.at("name");
            }
        }
    }
    ASSERT_NE(ipopt, nullptr);
    EXPECT_EQ(parameter(*ipopt, "scale_objective").at("default"), json(true));
    EXPECT_EQ(parameter(*ipopt, "max_iterations").at("default"), json(500));
    ASSERT_NE(layout_constraint, nullptr);
    EXPECT_EQ(parameter(*layout_constraint, "disturbance_positions").at("default"), json::array());
    EXPECT_EQ(parameter(*layout_constraint, "disturbance_positions").at("unit"), "m");
    ASSERT_NE(coprime, nullptr);
    const json& alpha = parameter(*coprime, "alpha");  // declared > 0 (exclusive), no upper bound
    EXPECT_EQ(alpha.at("default"), json(100.0));
    EXPECT_EQ(alpha.at("min"), json(0.0));
    EXPECT_EQ(alpha.at("min_exclusive"), json(true));
    EXPECT_FALSE(alpha.contains("max"));
    const json& iterations = parameter(*ipopt, "max_iterations");  // declared >= 1 (inclusive)
    EXPECT_EQ(iterations.at("min_exclusive"), json(false));
}

TEST(PluginsCli, ExclusiveUpperBoundsAreKept) {
    // gradient_descent's alpha_hat is in (0, 0.5): open at both ends, in the JSON and the listing.
    const CliResult j = run_cli("plugins gradient_descent --json");
    ASSERT_EQ(j.exit_code, 0) << j.err;
    const json gd = j.json().at("plugins")[0];
    const json& alpha = parameter(gd, "alpha_hat");
    EXPECT_EQ(alpha.at("max"), json(0.5));
    EXPECT_EQ(alpha.at("max_exclusive"), json(true));
    EXPECT_EQ(alpha.at("min_exclusive"), json(true));
    const json mfd = run_cli("plugins mfd --json").json().at("plugins")[0];
    EXPECT_EQ(parameter(mfd, "theta").at("min_exclusive"), json(false));
    const CliResult text = run_cli("plugins gradient_descent");
    ASSERT_EQ(text.exit_code, 0) << text.err;
    EXPECT_NE(text.out.find("(> 0, < 0.5)"), std::string::npos) << text.out;
}

TEST(PluginsCli, NameShowsOnePlugin) {
    const CliResult text = run_cli("plugins ipopt");
    ASSERT_EQ(text.exit_code, 0) << text.err;
    EXPECT_NE(text.out.find("optimizer ipopt"), std::string::npos) << text.out;
    EXPECT_EQ(text.out.find("nlopt"), std::string::npos) << text.out;
    EXPECT_EQ(text.out.find("plugin directories"), std::string::npos) << text.out;

    const CliResult j = run_cli("plugins ipopt --json");
    ASSERT_EQ(j.exit_code, 0) << j.err;
    ASSERT_EQ(j.json().at("plugins").size(), 1u);
    EXPECT_EQ(j.json().at("plugins")[0].at("name"), "ipopt");
}

TEST(PluginsCli, UnknownNameIsAUsageErrorWithSuggestion) {
    const CliResult r = run_cli("plugins ipopd");
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("no plugin named 'ipopd'"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("did you mean 'ipopt'"), std::string::npos) << r.err;
}

TEST(PluginsCli, LoadWarningsComeBeforeTheListing) {
    // A file that is not a shared library in an extra plugin directory fails to load.
    const std::filesystem::path dir = fresh_dir("plugins_cli", "broken");
    std::filesystem::create_directories(dir);
    std::ofstream(dir / "libflexloc_broken.so") << "not an ELF file\n";
    const std::string env = "FLEXLOC_PLUGIN_PATH='" + dir.string() + "' ";
    const std::string cmd = std::string("cd '") + FLEXLOC_SOURCE_DIR + "' && " + env + "'" + FLEXLOC_CLI + "' plugins 2>&1";
    FILE* pipe = ::popen(cmd.c_str(), "r");
    ASSERT_NE(pipe, nullptr);
    std::string merged;
    std::array<char, 4096> buf{};
    size_t n = 0;
    while ((n = std::fread(buf.data(), 1, buf.size(), pipe)) > 0) merged.append(buf.data(), n);
    ASSERT_EQ(::pclose(pipe), 0) << merged;
    const size_t warning = merged.find("warning: could not load");
    ASSERT_NE(warning, std::string::npos) << merged;
    EXPECT_LT(warning, merged.find("plugin directories")) << merged;
}

// The weightings are a plugin kind: listed, chosen by [weights] plugin (an unknown one is a
// config error at that key), reported by validate and eval with their notes.
TEST(PluginsCli, WeightingsAreListedChosenAndReported) {
    const CliResult list = run_cli("plugins --json");
    ASSERT_EQ(list.exit_code, 0) << list.err;
    const json all = list.json();
    std::vector<std::string> weightings;
    for (const json& p : all.at("plugins"))
        if (p.at("kind") == "weighting") weightings.push_back(p.at("name"));
    EXPECT_EQ(weightings, (std::vector<std::string>{"disturbance_spectrum", "transfer_function"}));

    const CliResult unknown = run_cli("validate configs/thesis/beam_6_1.toml --set weights.plugin=transfer_functoin");
    EXPECT_EQ(unknown.exit_code, 2) << unknown.err;
    EXPECT_NE(unknown.err.find("weights.plugin"), std::string::npos) << unknown.err;
    EXPECT_NE(unknown.err.find("did you mean 'transfer_function'"), std::string::npos) << unknown.err;

    const CliResult text = run_cli("validate configs/disturbance_spectrum/beam_measured_psd.toml");
    ASSERT_EQ(text.exit_code, 0) << text.err;
    EXPECT_NE(text.out.find("weights disturbance_spectrum"), std::string::npos) << text.out;
    EXPECT_NE(text.out.find("max error"), std::string::npos) << text.out;
    const CliResult eval = run_cli("eval configs/disturbance_spectrum/beam_measured_psd.toml --json");
    ASSERT_EQ(eval.exit_code, 0) << eval.err;
    EXPECT_EQ(eval.json().at("weighting"), "disturbance_spectrum");
    EXPECT_EQ(eval.json().at("weighting_notes").size(), 2u);
}


}  // namespace
}  // namespace flexloc::e2e
