// Tests of the engine's configuration: loading, sections, plugin names, arrays of tables (config.cpp).
#include "config_fixture.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

using namespace flexloc::test_support;

// ---- loading ----------------------------------------------------------------------------------

TEST_F(ConfigTest, MissingFileIsConfigError) {
    const ConfigError e = expect_config_error([&] { Config::load((directory_ / "nope.toml").string()); });
    EXPECT_EQ(e.where().file, (directory_ / "nope.toml").string());
    EXPECT_NE(e.problem().find("No such file"), std::string::npos) << e.problem();
}

TEST_F(ConfigTest, DirectoryIsConfigError) {
    const ConfigError e = expect_config_error([&] { Config::load(directory_.string()); });
    EXPECT_EQ(e.where().file, directory_.string());
    EXPECT_NE(e.problem().find("is a directory"), std::string::npos) << e.problem();
}

TEST_F(ConfigTest, SyntaxErrorHasLineAndColumn) {
    const std::string path = write("[controller]\nalpha = 3\nbeta = = 2\n");
    const ConfigError e = expect_config_error([&] { Config::load(path); });
    EXPECT_EQ(e.where().file, path);
    EXPECT_EQ(e.where().line, 3);
    EXPECT_GT(e.where().column, 0);
    EXPECT_EQ(e.key(), "syntax");
    EXPECT_NE(std::string(e.what()).find(path + ":3: syntax:"), std::string::npos) << e.what();
}

TEST_F(ConfigTest, DuplicateKeyIsSyntaxError) {
    const std::string path = write("[controller]\nalpha = 3\nalpha = 4\n");
    const ConfigError e = expect_config_error([&] { Config::load(path); });
    EXPECT_EQ(e.where().line, 3);
}

TEST_F(ConfigTest, AnEndlessOrHugeFileIsRefusedAtOnce) {
    const ConfigError e = expect_config_error([] { Config::load("/dev/zero"); });
    EXPECT_NE(e.problem().find("larger than 1 MiB"), std::string::npos) << e.problem();
    std::string big = "[controller]\nalpha = 1\n";
    big += "# " + std::string(1u << 20, 'x') + "\n";
    const ConfigError b = expect_config_error([&] { load(big); });
    EXPECT_NE(b.problem().find("larger than 1 MiB"), std::string::npos) << b.problem();
}

// ---- sections -----------------------------------------------------------------------------------

TEST_F(ConfigTest, CheckSectionsAcceptsKnown) {
    const Config config = load(kSample);
    EXPECT_NO_THROW(config.check_sections({"structure", "controller", "weights"}, {"actuator", "disturbance"}));
}

TEST_F(ConfigTest, CheckSectionsUnknownWithSuggestion) {
    const Config config = load("[structure]\nplugin = \"b\"\n\n[contoller]\nalpha = 1\n");
    const ConfigError e = expect_config_error(
        [&] { config.check_sections({"structure", "controller", "optimizer"}, {"actuator"}); });
    EXPECT_EQ(e.key(), "contoller");
    EXPECT_EQ(e.where().line, 4);
    EXPECT_EQ(e.problem(), "unknown section");
    EXPECT_EQ(e.fix(), "did you mean [controller]?");
}

TEST_F(ConfigTest, CheckSectionsSuggestsArrayOfTables) {
    const Config config = load("[[actuators]]\nposition = 0.1\n");
    const ConfigError e = expect_config_error([&] { config.check_sections({"structure"}, {"actuator"}); });
    EXPECT_EQ(e.key(), "actuators");
    EXPECT_EQ(e.where().line, 1);
    EXPECT_EQ(e.fix(), "did you mean [[actuator]]?");
}

TEST_F(ConfigTest, CheckSectionsUnknownKeyWithoutSuggestion) {
    const Config top = load("seed = 4\n[structure]\n");
    const ConfigError e = expect_config_error([&] { top.check_sections({"structure", "controller"}, {"actuator"}); });
    EXPECT_EQ(e.key(), "seed");
    EXPECT_EQ(e.where().line, 1);
    EXPECT_EQ(e.problem(), "unknown top-level key");
    EXPECT_EQ(e.fix(), "known sections: [structure], [controller], [[actuator]]");
}

TEST_F(ConfigTest, CheckSectionsWrongShape) {
    const Config single = load("[actuator]\nposition = 0.1\n");
    ConfigError e = expect_config_error([&] { single.check_sections({"structure"}, {"actuator"}); });
    EXPECT_EQ(e.key(), "actuator");
    EXPECT_NE(e.fix().find("[[actuator]]"), std::string::npos);
    const Config array = load("\n[[structure]]\nplugin = \"b\"\n");
    e = expect_config_error([&] { array.check_sections({"structure"}, {"actuator"}); });
    EXPECT_EQ(e.key(), "structure");
    EXPECT_EQ(e.where().line, 2);
    EXPECT_EQ(e.fix(), "write it as a [structure] section");
}

TEST_F(ConfigTest, PluginName) {
    const Config config = load("[structure]\nplugin = \"beam_modal\"\n\n[controller]\nalpha = 1\n[optimizer]\nplugin = 3\n");
    EXPECT_EQ(config.plugin_name("structure"), "beam_modal");
    EXPECT_EQ(config.plugin_name("controller", "coprime"), "coprime");
    EXPECT_EQ(config.plugin_name("constraints", "box"), "box");
    EXPECT_TRUE(config.has("controller"));
    EXPECT_FALSE(config.has("constraints"));

    ConfigError e = expect_config_error([&] { config.plugin_name("controller"); });
    EXPECT_EQ(e.key(), "controller.plugin");
    EXPECT_EQ(e.where().line, 4);
    EXPECT_NE(e.fix().find("add plugin = \"<name>\" to [controller]"), std::string::npos) << e.fix();
    EXPECT_NE(e.fix().find("flexloc plugins"), std::string::npos) << e.fix();

    e = expect_config_error([&] { config.plugin_name("constraints"); });
    EXPECT_EQ(e.key(), "constraints");
    EXPECT_NE(e.problem().find("[constraints] section is missing"), std::string::npos) << e.problem();

    e = expect_config_error([&] { config.plugin_name("optimizer"); });
    EXPECT_EQ(e.key(), "optimizer.plugin");
    EXPECT_NE(e.problem().find("must be a string"), std::string::npos) << e.problem();
}

// ---- arrays of tables ------------------------------------------------------------------------------

TEST_F(ConfigTest, ArrayOfTables) {
    const Config config = load(kSample);
    ASSERT_EQ(config.array_size("actuator"), 2);
    EXPECT_EQ(config.array_size("disturbance"), 0);
    const ParameterSet second = config.array_entry("actuator", 1, pair_specs());
    EXPECT_EQ(second.section(), "actuator[2]");
    EXPECT_DOUBLE_EQ(second.real("position"), 0.35);
    EXPECT_EQ(second.where("position").line, line_of("position = 0.35"));
    EXPECT_EQ(config.plugin_name("actuator[1]", "point"), "point");
    EXPECT_THROW(config.array_entry("actuator", 2, pair_specs()), flexloc::Error);
}

TEST_F(ConfigTest, ArrayEntryErrorsNameTheEntry) {
    const Config config = load("[[actuator]]\nposition = 0.2\n\n[[actuator]]\nposition = 1.5\n");
    const ConfigError e = expect_config_error([&] { config.array_entry("actuator", 1, pair_specs()); });
    EXPECT_EQ(e.key(), "actuator[2].position");
    EXPECT_EQ(e.where().line, 5);
    EXPECT_NE(e.fix().find("in [0, 1] in m"), std::string::npos) << e.fix();

    const Config missing = load("[[actuator]]\nposition = 0.2\n\n[[actuator]]\nplace = 0.5\n");
    const ConfigError unknown = expect_config_error([&] { missing.array_entry("actuator", 1, pair_specs()); });
    EXPECT_EQ(unknown.key(), "actuator[2].place");
    EXPECT_EQ(unknown.where().line, 5);
}

TEST_F(ConfigTest, ArraySizeOfNonArray) {
    const Config config = load("actuator = 3\n");
    const ConfigError e = expect_config_error([&] { config.array_size("actuator"); });
    EXPECT_EQ(e.key(), "actuator");
}
