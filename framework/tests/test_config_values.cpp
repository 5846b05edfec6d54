// Tests of the engine's value checking: sections against their ParameterSpecs (config_values.cpp).
#include "config_fixture.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

using namespace flexloc::test_support;

// ---- values and defaults ------------------------------------------------------------------------

TEST_F(ConfigTest, LoadsAndValidatesSection) {
    const Config config = load(kSample);
    const ParameterSet p = config.parameters("controller", controller_specs());
    EXPECT_DOUBLE_EQ(p.real("alpha"), 30.0);  // integer accepted for a real
    EXPECT_DOUBLE_EQ(p.real("beta"), 1.5);
    EXPECT_EQ(p.string("method"), "exact");
    EXPECT_TRUE(p.given("alpha"));
    EXPECT_EQ(p.where("alpha").line, line_of("alpha = 30"));
    EXPECT_EQ(p.where("alpha").file, config.path());
    EXPECT_EQ(p.section(), "controller");
    EXPECT_EQ(p.transfer_function("weight").num, (std::vector<double>{10.0}));
    EXPECT_EQ(p.transfer_function("weight").den, (std::vector<double>{0.03, 1.0}));
}

TEST_F(ConfigTest, DefaultsAreFilledIn) {
    const Config config = load("[controller]\nalpha = 2\n");
    const ParameterSet p = config.parameters("controller", controller_specs());
    EXPECT_DOUBLE_EQ(p.real("beta"), 1.1);
    EXPECT_EQ(p.integer("iterations"), 50);
    EXPECT_EQ(p.string("method"), "approximate");
    EXPECT_FALSE(p.boolean("verbose"));
    EXPECT_TRUE(p.real_list("frequencies").empty());
    EXPECT_FALSE(p.given("beta"));
    EXPECT_EQ(p.where("beta").line, 1);  // the section header
}

TEST_F(ConfigTest, DefaultsAreWidenedToTheDeclaredType) {
    ParameterSpec gain = real_spec("gain", 3LL);  // a plugin wrote an integer default for a real
    ParameterSpec list;
    list.name = "list";
    list.type = ParamType::real_list;
    list.default_value = 0.5;
    ParameterSpec tf;
    tf.name = "tf";
    tf.type = ParamType::transfer_function;
    tf.default_value = 2.0;
    const Config config = load("[s]\n");
    const ParameterSet p = config.parameters("s", {gain, list, tf});
    EXPECT_DOUBLE_EQ(p.real("gain"), 3.0);
    EXPECT_EQ(p.real_list("list"), (std::vector<double>{0.5}));
    EXPECT_EQ(p.transfer_function("tf").den, (std::vector<double>{1.0}));
}

TEST_F(ConfigTest, MissingSectionUsesDefaultsAndReportsRequired) {
    const Config config = load("[structure]\nplugin = \"beam\"\n");
    const ConfigError e = expect_config_error([&] { config.parameters("controller", controller_specs()); });
    EXPECT_EQ(e.key(), "controller.alpha");
    EXPECT_EQ(e.problem(), "required key is missing");
    EXPECT_NE(e.fix().find("alpha = a real number"), std::string::npos) << e.fix();
    EXPECT_NE(e.fix().find("[controller]"), std::string::npos) << e.fix();
}

TEST_F(ConfigTest, MissingRequiredKeyPointsAtSection) {
    const Config config = load("# x\n\n[controller]\nbeta = 2\n");
    const ConfigError e = expect_config_error([&] { config.parameters("controller", controller_specs()); });
    EXPECT_EQ(e.key(), "controller.alpha");
    EXPECT_EQ(e.where().line, 3);
    EXPECT_NE(e.fix().find("(control weight)"), std::string::npos) << e.fix();
}

// ---- validation errors -------------------------------------------------------------------------

TEST_F(ConfigTest, UnknownKeyWithSuggestion) {
    const Config config = load("[controller]\nplugin = \"coprime\"\nalhpa = 30\n");
    const ConfigError e = expect_config_error([&] { config.parameters("controller", controller_specs()); });
    EXPECT_EQ(e.key(), "controller.alhpa");
    EXPECT_EQ(e.where().line, 3);
    EXPECT_EQ(e.problem(), "unknown key");
    EXPECT_EQ(e.fix(), "did you mean 'alpha' (a real number in (0, 1000] in 1)?");
    EXPECT_EQ(std::string(e.what()).rfind(config.path() + ":3: controller.alhpa: unknown key (fix: did you mean", 0),
              0u)
        << e.what();
}

TEST_F(ConfigTest, UnknownKeyWithoutSuggestionListsKnownKeys) {
    const Config config = load("[controller]\nalpha = 30\nzzzzzz = 1\n");
    const ConfigError e = expect_config_error([&] { config.parameters("controller", controller_specs()); });
    EXPECT_EQ(e.key(), "controller.zzzzzz");
    EXPECT_NE(e.fix().find("known keys of [controller]: alpha, beta, iterations"), std::string::npos) << e.fix();
}

TEST_F(ConfigTest, PluginKeyIgnoredByDefaultButNotWhenNotListed) {
    const Config config = load("[controller]\nplugin = \"x\"\nalpha = 1\n");
    EXPECT_NO_THROW(config.parameters("controller", controller_specs()));
    const ConfigError e = expect_config_error([&] { config.parameters("controller", controller_specs(), {}); });
    EXPECT_EQ(e.key(), "controller.plugin");
}

TEST_F(ConfigTest, WrongType) {
    const Config config = load("[controller]\nalpha = \"big\"\n");
    const ConfigError e = expect_config_error([&] { config.parameters("controller", controller_specs()); });
    EXPECT_EQ(e.key(), "controller.alpha");
    EXPECT_EQ(e.where().line, 2);
    EXPECT_NE(e.problem().find("a string (\"big\")"), std::string::npos) << e.problem();
    EXPECT_NE(e.fix().find("a real number in (0, 1000] in 1"), std::string::npos) << e.fix();
}

TEST_F(ConfigTest, IntegerAcceptsIntegralRealOnly) {
    Config good = load("[controller]\nalpha = 1\niterations = 2e2\n");
    EXPECT_EQ(good.parameters("controller", controller_specs()).integer("iterations"), 200);
    const Config bad = load("[controller]\nalpha = 1\niterations = 2.5\n");
    const ConfigError e = expect_config_error([&] { bad.parameters("controller", controller_specs()); });
    EXPECT_EQ(e.key(), "controller.iterations");
    EXPECT_EQ(e.where().line, 3);
    EXPECT_NE(e.problem().find("not an integer"), std::string::npos);
}

TEST_F(ConfigTest, OutOfRange) {
    {
        const Config config = load("[controller]\nalpha = 0\n");  // min exclusive
        const ConfigError e = expect_config_error([&] { config.parameters("controller", controller_specs()); });
        EXPECT_EQ(e.key(), "controller.alpha");
        EXPECT_NE(e.problem().find("must be > 0"), std::string::npos) << e.problem();
    }
    {
        const Config config = load("[controller]\nalpha = 1\n\niterations = 5000\n");
        const ConfigError e = expect_config_error([&] { config.parameters("controller", controller_specs()); });
        EXPECT_EQ(e.key(), "controller.iterations");
        EXPECT_EQ(e.where().line, 4);
        EXPECT_NE(e.problem().find("must be <= 1000"), std::string::npos) << e.problem();
        EXPECT_NE(e.fix().find("an integer in [1, 1000]"), std::string::npos) << e.fix();
    }
    {
        const Config config = load("[controller]\nalpha = 1\nbeta = 0.5\n");
        const ConfigError e = expect_config_error([&] { config.parameters("controller", controller_specs()); });
        EXPECT_NE(e.problem().find("must be >= 1"), std::string::npos) << e.problem();
    }
}

TEST_F(ConfigTest, IntegersAreCheckedAsTheir64BitValue) {
    // 2^53 + 1 rounds to 2^53 as a double; against a max of 2^53 it must still be refused.
    std::vector<ParameterSpec> specs = controller_specs();
    for (ParameterSpec& s : specs)
        if (s.name == "iterations") s.max = 9007199254740992.0;
    const Config above = load("[controller]\nalpha = 1\niterations = 9007199254740993\n");
    const ConfigError e = expect_config_error([&] { above.parameters("controller", specs); });
    EXPECT_NE(e.problem().find("9007199254740993 is out of range: must be <= 9007199254740992"), std::string::npos)
        << e.problem();
    const Config at = load("[controller]\nalpha = 1\niterations = 9007199254740992\n");
    EXPECT_EQ(at.parameters("controller", specs).integer("iterations"), 9007199254740992LL);
    // A whole-number real beyond 2^63 is no integer of any plugin.
    const Config huge = load("[controller]\nalpha = 1\niterations = 1e19\n");
    const ConfigError h = expect_config_error([&] { huge.parameters("controller", specs); });
    EXPECT_NE(h.problem().find("beyond the 64-bit integer range"), std::string::npos) << h.problem();
}

TEST_F(ConfigTest, ChoicesWithSuggestion) {
    const Config config = load("[controller]\nalpha = 1\nmethod = \"exakt\"\n");
    const ConfigError e = expect_config_error([&] { config.parameters("controller", controller_specs()); });
    EXPECT_EQ(e.key(), "controller.method");
    EXPECT_NE(e.problem().find("did you mean \"exact\"?"), std::string::npos) << e.problem();
    EXPECT_NE(e.fix().find("one of \"approximate\", \"exact\""), std::string::npos) << e.fix();
}

TEST_F(ConfigTest, NonFiniteNumbersAreErrors) {
    for (const std::string value : {"nan", "inf", "-inf"}) {
        const Config config = load("[controller]\nalpha = " + value + "\n");
        const ConfigError e = expect_config_error([&] { config.parameters("controller", controller_specs()); });
        EXPECT_EQ(e.key(), "controller.alpha") << value;
        EXPECT_NE(e.problem().find("not finite"), std::string::npos) << e.problem();
    }
    const Config list = load("[controller]\nalpha = 1\nfrequencies = [1, nan]\n");
    const ConfigError e = expect_config_error([&] { list.parameters("controller", controller_specs()); });
    EXPECT_EQ(e.key(), "controller.frequencies");
    EXPECT_NE(e.problem().find("entry 2"), std::string::npos) << e.problem();
}

TEST_F(ConfigTest, RealList) {
    Config single = load("[controller]\nalpha = 1\nfrequencies = 3\n");
    EXPECT_EQ(single.parameters("controller", controller_specs()).real_list("frequencies"),
              (std::vector<double>{3.0}));
    Config many = load("[controller]\nalpha = 1\nfrequencies = [1, 2.5, 4]\n");
    EXPECT_EQ(many.parameters("controller", controller_specs()).real_list("frequencies"),
              (std::vector<double>{1.0, 2.5, 4.0}));
    const Config negative = load("[controller]\nalpha = 1\nfrequencies = [1, -2]\n");
    ConfigError e = expect_config_error([&] { negative.parameters("controller", controller_specs()); });
    EXPECT_NE(e.problem().find("entry 2 (-2) is out of range"), std::string::npos) << e.problem();
    EXPECT_NE(e.fix().find("each >= 0 in rad/s"), std::string::npos) << e.fix();
    const Config strings = load("[controller]\nalpha = 1\nfrequencies = [\"a\"]\n");
    e = expect_config_error([&] { strings.parameters("controller", controller_specs()); });
    EXPECT_NE(e.problem().find("entry 1 is a string"), std::string::npos) << e.problem();
}

TEST_F(ConfigTest, TransferFunctionForms) {
    Config gain = load("[controller]\nalpha = 1\nweight = 5\n");
    const TransferFunction k = gain.parameters("controller", controller_specs()).transfer_function("weight");
    EXPECT_EQ(k.num, (std::vector<double>{5.0}));
    EXPECT_EQ(k.den, (std::vector<double>{1.0}));

    Config table = load("[controller]\nalpha = 1\n[controller.weight]\nnum = [1, 0]\nden = [1, 2, 3]\n");
    const TransferFunction tf = table.parameters("controller", controller_specs()).transfer_function("weight");
    EXPECT_EQ(tf.num, (std::vector<double>{1.0, 0.0}));
    EXPECT_EQ(tf.den, (std::vector<double>{1.0, 2.0, 3.0}));
}

TEST_F(ConfigTest, TransferFunctionErrors) {
    const std::vector<std::pair<std::string, std::string>> cases = {
        {"{num = [1], den = [0, 1]}", "leading coefficient of 'den' is 0"},
        {"{num = [1], den = []}", "'den' is empty"},
        {"{num = [1]}", "has no 'den'"},
        {"{num = [1, 2, 3], den = [1, 1]}", "improper"},
        {"{num = [1], den = [1], gain = 2}", "unknown key 'gain'"},
        {"{num = [1], den = [inf]}", "not finite"},
        {"{num = \"x\", den = [1]}", "not a list of coefficients"},
        {"\"ten\"", "wrong type"},
    };
    for (const auto& [value, expected] : cases) {
        const Config config = load("[controller]\nalpha = 1\n\nweight = " + value + "\n");
        const ConfigError e = expect_config_error([&] { config.parameters("controller", controller_specs()); });
        EXPECT_EQ(e.key(), "controller.weight") << value;
        EXPECT_EQ(e.where().line, 4) << value;
        EXPECT_NE(e.problem().find(expected), std::string::npos) << value << " -> " << e.problem();
        EXPECT_NE(e.fix().find("{num = [...], den = [...]}"), std::string::npos) << e.fix();
    }
    // Leading zeros in the numerator do not make it improper.
    Config ok = load("[controller]\nalpha = 1\nweight = {num = [0, 0, 4], den = [1, 1]}\n");
    EXPECT_NO_THROW(ok.parameters("controller", controller_specs()));
}

TEST_F(ConfigTest, SectionThatIsNotATable) {
    const Config config = load("controller = 3\n");
    const ConfigError e = expect_config_error([&] { config.parameters("controller", controller_specs()); });
    EXPECT_EQ(e.key(), "controller");
    EXPECT_EQ(e.where().line, 1);
}
