// Tests of the engine's TOML writer: the resolved configuration (config_toml_writer.cpp).
#include "config_fixture.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

using namespace flexloc::test_support;

// ---- resolved TOML -----------------------------------------------------------------------------------

TEST_F(ConfigTest, ResolvedTomlRoundTrip) {
    Config config = load(kSample);
    config.apply_override("controller.alpha=12.5");
    config.apply_override("actuator[3].position=0.5");
    config.apply_override("controller.weight={num=[10], den=[0.03,1]}");
    const std::string resolved = config.resolved_toml();
    EXPECT_NE(resolved.find("[[actuator]]"), std::string::npos) << resolved;
    const Config again = Config::parse(resolved, "resolved.toml");
    EXPECT_EQ(again.path(), "resolved.toml");
    const ParameterSet p = again.parameters("controller", controller_specs());
    EXPECT_DOUBLE_EQ(p.real("alpha"), 12.5);
    EXPECT_EQ(p.string("method"), "exact");
    EXPECT_EQ(p.transfer_function("weight").den, (std::vector<double>{0.03, 1.0}));
    ASSERT_EQ(again.array_size("actuator"), 3);
    EXPECT_DOUBLE_EQ(again.array_entry("actuator", 2, pair_specs()).real("position"), 0.5);
    EXPECT_EQ(again.plugin_name("structure"), "beam_modal");
    EXPECT_EQ(again.root(), config.root());
}

TEST_F(ConfigTest, ResolvedTomlIsReadable) {
    Config config = load("title = \"run \\\"one\\\"\"\n\n[structure]\nplugin = \"beam\"\nlength = 1.0\n"
                         "[structure.material]\nE = 7e10\n\n[controller]\nbeta = 1.5\nalpha = 30\n"
                         "weight = {num = [10], den = [0.03, 1]}\n\n[[actuator]]\nposition = 0.2\n"
                         "[actuator.patch]\nwidth = 0.01\n");
    config.apply_override("controller.gamma=2");
    config.apply_override("controller.beta=2.5");  // replaced in place
    const std::string resolved = config.resolved_toml();
    const std::string expected = "title = \"run \\\"one\\\"\"\n"
                                 "\n[structure]\nplugin = \"beam\"\nlength = 1.0\n"
                                 "\n[structure.material]\nE = 70000000000.0\n"
                                 "\n[controller]\nbeta = 2.5\nalpha = 30\nweight = { den = [0.03, 1], num = [10] }\n"
                                 "gamma = 2\n"
                                 "\n[[actuator]]\nposition = 0.2\n"
                                 "\n[actuator.patch]\nwidth = 0.01\n";
    EXPECT_EQ(resolved, expected);
    const Config again = Config::parse(resolved, "resolved.toml");
    EXPECT_EQ(again.root(), config.root());
}

TEST_F(ConfigTest, ResolvedTomlKeepsSpecialValues) {
    Config config = load("[a]\nx = nan\ny = -inf\nz = 1e-300\n\"odd key\" = \"tab\\there\"\nd = 1979-05-27\n");
    const Config again = Config::parse(config.resolved_toml(), "resolved.toml");
    const toml::table& a = *again.table("a");
    EXPECT_TRUE(std::isnan(a["x"].value<double>().value()));
    EXPECT_EQ(a["y"].value<double>().value(), -std::numeric_limits<double>::infinity());
    EXPECT_EQ(a["z"].value<double>().value(), 1e-300);
    EXPECT_EQ(a["odd key"].value<std::string>().value(), "tab\there");
    EXPECT_EQ(a["d"].as_date()->get().year, 1979);
}
