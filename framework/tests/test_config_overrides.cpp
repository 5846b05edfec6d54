// Tests of the engine's --set overrides and `--vary` value lists (config_overrides.cpp).
#include "config_fixture.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

using namespace flexloc::test_support;

// ---- overrides ---------------------------------------------------------------------------------------

TEST_F(ConfigTest, OverrideReplacesValueAndRecordsLocation) {
    Config config = load(kSample);
    config.apply_override("controller.alpha=12.5");
    const ParameterSet p = config.parameters("controller", controller_specs());
    EXPECT_DOUBLE_EQ(p.real("alpha"), 12.5);
    EXPECT_EQ(p.where("alpha").file, "--set controller.alpha=12.5");
    EXPECT_EQ(p.where("alpha").line, 0);
    // Other keys keep their file location.
    EXPECT_EQ(p.where("beta").line, line_of("beta = 1.5"));
}

TEST_F(ConfigTest, OverrideErrorNamesTheAssignment) {
    Config config = load(kSample);
    config.apply_override("controller.alpha=-1");
    const ConfigError e = expect_config_error([&] { config.parameters("controller", controller_specs()); });
    EXPECT_EQ(e.key(), "controller.alpha");
    EXPECT_EQ(std::string(e.what()).rfind("--set controller.alpha=-1: controller.alpha: ", 0), 0u) << e.what();
}

TEST_F(ConfigTest, OverrideValueForms) {
    Config config = load(kSample);
    config.apply_override("controller.plugin=coprime_exact");  // bare text is a string
    config.apply_override("controller.method=\"approximate\"");
    config.apply_override("controller.frequencies=[0.1, 0.2]");
    config.apply_override("controller.weight={num=[10], den=[0.03,1]}");
    config.apply_override("controller.verbose=true");
    config.apply_override(" controller.iterations = 7 ");  // spaces around key and value
    EXPECT_EQ(config.plugin_name("controller"), "coprime_exact");
    const ParameterSet p = config.parameters("controller", controller_specs());
    EXPECT_EQ(p.string("method"), "approximate");
    EXPECT_EQ(p.real_list("frequencies"), (std::vector<double>{0.1, 0.2}));
    EXPECT_EQ(p.transfer_function("weight").den, (std::vector<double>{0.03, 1.0}));
    EXPECT_TRUE(p.boolean("verbose"));
    EXPECT_EQ(p.integer("iterations"), 7);
    EXPECT_EQ(p.where("weight").file, "--set controller.weight={num=[10], den=[0.03,1]}");
}

TEST_F(ConfigTest, OverrideArrayEntries) {
    Config config = load(kSample);
    config.apply_override("actuator[2].position=0.3");
    config.apply_override("actuator[3].position=0.5");  // appends an entry
    ASSERT_EQ(config.array_size("actuator"), 3);
    EXPECT_DOUBLE_EQ(config.array_entry("actuator", 1, pair_specs()).real("position"), 0.3);
    const ParameterSet third = config.array_entry("actuator", 2, pair_specs());
    EXPECT_DOUBLE_EQ(third.real("position"), 0.5);
    EXPECT_EQ(third.where("position").file, "--set actuator[3].position=0.5");
    // The first entry keeps its file line.
    EXPECT_EQ(config.array_entry("actuator", 0, pair_specs()).where("position").line, line_of("position = 0.2"));
}

TEST_F(ConfigTest, OverrideCreatesSectionsAndNewKeysAreValidatedLater) {
    Config config = load(kSample);
    config.apply_override("optimizer.tolerance=1e-6");
    config.apply_override("disturbance[1].position=0.4");
    EXPECT_TRUE(config.has("optimizer"));
    EXPECT_EQ(config.array_size("disturbance"), 1);
    EXPECT_EQ(config.location("optimizer").file, "--set optimizer.tolerance=1e-6");
    EXPECT_EQ(config.location("disturbance[1]").file, "--set disturbance[1].position=0.4");

    config.apply_override("controller.alhpa=3");
    const ConfigError e = expect_config_error([&] { config.parameters("controller", controller_specs()); });
    EXPECT_EQ(e.key(), "controller.alhpa");
    EXPECT_EQ(e.where().file, "--set controller.alhpa=3");
    EXPECT_NE(e.fix().find("did you mean 'alpha'"), std::string::npos) << e.fix();
}

TEST_F(ConfigTest, OverrideEntriesOfListsInsideValues) {
    // Table 6.6 (b): W_dist = 10/(C_Ww s + 1) with C_Ww varied is den[1] of the weight.
    Config config = load(kSample + std::string("\n[[disturbance]]\nposition = 0.5\nweight = {num = [10], den = [0.03, 1]}\n"));
    config.apply_override("disturbance[1].weight.den[1]=0.2");
    config.apply_override("controller.weight.num[2]=5");  // appends an entry: num = [10, 5]
    const toml::node* den = config.node("disturbance[1].weight.den");
    ASSERT_TRUE(den && den->is_array());
    EXPECT_DOUBLE_EQ(den->as_array()->get(0)->value<double>().value(), 0.2);
    EXPECT_DOUBLE_EQ(den->as_array()->get(1)->value<double>().value(), 1.0);
    const ParameterSet p = config.parameters("controller", controller_specs());
    EXPECT_EQ(p.transfer_function("weight").num, (std::vector<double>{10.0, 5.0}));
    EXPECT_EQ(p.transfer_function("weight").den, (std::vector<double>{0.03, 1.0}));
    EXPECT_EQ(config.location("disturbance[1].weight.den[1]").file, "--set disturbance[1].weight.den[1]=0.2");
    // The untouched entry keeps its file location; the whole value is replaced by a later --set.
    EXPECT_EQ(config.location("disturbance[1].weight.den[2]").file, config.path());
    config.apply_override("disturbance[1].weight={num = [1], den = [1, 1]}");
    EXPECT_EQ(config.overrides().count("disturbance[1].weight.den[1]"), 0u);
    const Config again = Config::parse(config.resolved_toml(), "resolved.toml");
    EXPECT_EQ(again.root(), config.root());
}

TEST(SplitValueList, CommasBetweenTomlValuesOnly) {
    using flexloc::engine::split_value_list;
    using V = std::vector<std::string>;
    EXPECT_EQ(split_value_list("0.015,0.02, 1", "--vary a=..."), (V{"0.015", "0.02", "1"}));
    EXPECT_EQ(split_value_list("{num = [10], den = [0.01, 1]},{num = [10], den = [0.02, 1]}", "o"),
              (V{"{num = [10], den = [0.01, 1]}", "{num = [10], den = [0.02, 1]}"}));
    EXPECT_EQ(split_value_list("[1, 2],[3]", "o"), (V{"[1, 2]", "[3]"}));
    EXPECT_EQ(split_value_list(R"("a,b",'c,d',"e\",f",bare)", "o"), (V{R"("a,b")", "'c,d'", R"("e\",f")", "bare"}));
    EXPECT_EQ(split_value_list("{a = {b = [1, {c = 2}]}}", "o"), (V{"{a = {b = [1, {c = 2}]}}"}));
    const std::vector<std::pair<std::string, std::string>> bad = {
        {"1,,2", "value 2 of the list is empty"}, {"1,", "value 2 of the list is empty"},
        {"{a = [1, 2}", "unexpected '}'"},        {"[1, 2", "']' is missing"},
        {"\"open,1", "quote \" is not closed"},   {"1]", "unexpected ']'"},
    };
    for (const auto& [list, expected] : bad) {
        const ConfigError e = expect_config_error([&] { split_value_list(list, "--vary k=" + list); });
        EXPECT_EQ(e.where().file, "--vary k=" + list);
        EXPECT_EQ(e.key(), "--vary");
        EXPECT_NE(e.problem().find(expected), std::string::npos) << list << " -> " << e.problem();
        EXPECT_FALSE(e.fix().empty());
    }
}

TEST_F(ConfigTest, WholeTableOverrideSupersedesInnerOverrides) {
    Config config = load(kSample);
    config.apply_override("controller.weight.num=[3]");
    config.apply_override("controller.weight={num=[1], den=[1, 1]}");
    EXPECT_EQ(config.location("controller.weight.num").file, "--set controller.weight={num=[1], den=[1, 1]}");
    EXPECT_EQ(config.overrides().size(), 1u);
}

TEST_F(ConfigTest, MalformedOverrides) {
    Config config = load(kSample);
    const std::vector<std::pair<std::string, std::string>> cases = {
        {"controller.alpha", "has no '='"},
        {"=3", "not a valid key"},
        {"controller..alpha=3", "not a valid key"},
        {"controller.alpha=", "no value"},
        {"actuator[0].position=1", "numbered from 1"},
        {"actuator[x].position=1", "not a valid key"},
        {"actuator[5].position=1", "has 2 entries"},
        {"controller[1].alpha=1", "not an array"},
        {"controller.alpha[1]=1", "not an array"},
        {"controller.weight.den[4]=1", "has 2 entries"},
        {"controller.weight.den[1].x=1", "not a table"},
        {"controller.weight.den[3].x=1", "list of values"},
        {"controller.alpha.x=1", "not a table"},
        {"controller.frequencies=[1, 2", "cannot parse the value"},
        {"controller.method=\"open", "cannot parse the value"},
    };
    for (const auto& [assignment, expected] : cases) {
        const ConfigError e = expect_config_error([&] { config.apply_override(assignment); });
        EXPECT_EQ(e.key(), "--set") << assignment;
        EXPECT_EQ(e.where().file, "--set " + assignment);
        EXPECT_NE(e.problem().find(expected), std::string::npos) << assignment << " -> " << e.problem();
        EXPECT_FALSE(e.fix().empty()) << assignment;
    }
    // A failing assignment leaves the configuration untouched, even where it had created tables.
    const toml::table before = config.root();
    EXPECT_THROW(config.apply_override("fresh.list[2].x=1"), ConfigError);
    EXPECT_EQ(config.root(), before);
    EXPECT_FALSE(config.has("fresh"));
    EXPECT_THROW(config.apply_override("actuator[3].x[2].y=1"), ConfigError);
    EXPECT_EQ(config.array_size("actuator"), 2);
    EXPECT_DOUBLE_EQ(config.parameters("controller", controller_specs()).real("alpha"), 30.0);
}
