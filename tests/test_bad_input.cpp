// Bad input: one clear message (what, where, how to fix) and a non-zero exit; never a crash.
#include "cli_runner.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

using flexloc::e2e::run_cli;

namespace {

// Writes a variant of beam_6_1.toml with `from` replaced by `to` and returns its path.
std::string variant(const std::string& name, const std::string& from, const std::string& to) {
    std::ifstream in(std::string(FLEXLOC_SOURCE_DIR) + "/configs/thesis/beam_6_1.toml");
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const size_t at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    text.replace(at, from.size(), to);
    const std::string path = std::string(FLEXLOC_BINARY_DIR) + "/tests/bad_" + name + ".toml";
    std::ofstream(path) << text;
    return path;
}

void expect_message(const flexloc::e2e::CliResult& r, int code, std::initializer_list<const char*> parts) {
    EXPECT_EQ(r.exit_code, code) << r.err;
    for (const char* p : parts) EXPECT_NE(r.err.find(p), std::string::npos) << "missing '" << p << "' in: " << r.err;
    EXPECT_EQ(r.err.find("terminate"), std::string::npos) << r.err;
}

}  // namespace

TEST(BadInput, MissingPlugin) {
    expect_message(run_cli("eval " + variant("no_plugin", "plugin = \"coprime_improved\"\n", "")), 2, {"controller", "plugin"});
}

TEST(BadInput, UnknownPlugin) {
    expect_message(run_cli("eval configs/thesis/beam_6_1.toml --set controller.plugin=coprime_improvd"), 2,
                   {"coprime_improvd", "coprime_improved"});
}

TEST(BadInput, UnknownKeyNamesLineAndSuggestion) {
    const auto r = run_cli("eval " + variant("unknown_key", "alpha = 100.0", "alpah = 100.0"));
    expect_message(r, 2, {"bad_unknown_key.toml:", "controller.alpah", "alpha"});
}

TEST(BadInput, PairOutsideTheBeam) {
    expect_message(run_cli("eval " + variant("pair_outside", "position = 0.65", "position = 1.65")), 2,
                   {"bad_pair_outside.toml:", "actuator[2].position", "outside"});
    expect_message(run_cli("eval configs/thesis/beam_6_1.toml --x 0.3,1.2"), 1, {"pair2.x", "outside"});
}

TEST(BadInput, NonPositiveDamping) {
    expect_message(run_cli("eval " + variant("damping", "damping = 0.001", "damping = -0.01")), 2,
                   {"bad_damping.toml:", "structure.damping"});
}

TEST(BadInput, WeightWithRepeatedPoles) {
    expect_message(run_cli("eval " + variant("repeated", "den = [0.03, 1.0]", "den = [1.0, 2.0, 1.0]")), 2,
                   {"bad_repeated.toml", "disturbance[1].weight", "repeated pole"});
}

TEST(BadInput, UnstableClosedLoop) {
    // Hiramoto's design neglects damping: with both pairs on nodes of mode 10 (0.2 L, 0.3 L) that
    // mode is neither damped nor controlled, the loop is only marginally stable and H2 is infinite.
    expect_message(run_cli("eval configs/thesis/beam_6_1_hiramoto.toml --x 0.2,0.3"), 3,
                   {"closed_loop_unstable", "marginally stable"});
}

TEST(BadInput, MalformedDesignPointAndOverride) {
    expect_message(run_cli("eval configs/thesis/beam_6_1.toml --x 0.3"), 1, {"--x", "2"});
    expect_message(run_cli("eval configs/thesis/beam_6_1.toml --set controller.alpha"), 2, {"--set"});
    expect_message(run_cli("eval configs/thesis/beam_6_1.toml --set controller.alpha=-3"), 2, {"controller.alpha"});
    expect_message(run_cli("eval configs/thesis/missing.toml"), 2, {"missing.toml"});
}
