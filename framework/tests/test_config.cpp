#include "flexloc/engine/config.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <unistd.h>

using flexloc::ConfigError;
using flexloc::ParameterSet;
using flexloc::ParameterSpec;
using flexloc::ParamType;
using flexloc::TransferFunction;
using flexloc::engine::Config;

namespace {

// A TOML file in a per-process temp directory, removed with the fixture.
class ConfigTest : public ::testing::Test {
protected:
    void SetUp() override {
        directory_ = std::filesystem::temp_directory_path() /
                     ("flexloc_test_config_" + std::to_string(::getpid()) + "_" +
                      ::testing::UnitTest::GetInstance()->current_test_info()->name());
        std::filesystem::create_directories(directory_);
    }
    void TearDown() override { std::filesystem::remove_all(directory_); }

    std::string write(const std::string& text, const std::string& name = "run.toml") {
        const std::string path = (directory_ / name).string();
        std::ofstream(path) << text;
        text_ = text;
        return path;
    }
    Config load(const std::string& text) { return Config::load(write(text)); }

    // 1-based line of the first line containing `needle` in the last written file.
    int line_of(const std::string& needle) const {
        const std::size_t at = text_.find(needle);
        EXPECT_NE(at, std::string::npos) << needle;
        return 1 + static_cast<int>(std::count(text_.begin(), text_.begin() + static_cast<long>(at), '\n'));
    }

    std::filesystem::path directory_;
    std::string text_;
};

ParameterSpec real_spec(std::string name, flexloc::ParameterValue def = {}) {
    ParameterSpec spec;
    spec.name = std::move(name);
    spec.type = ParamType::real;
    spec.default_value = std::move(def);
    return spec;
}

// A controller plugin's declarations, as a plugin would write them.
std::vector<ParameterSpec> controller_specs() {
    ParameterSpec alpha = real_spec("alpha");
    alpha.unit = "1";
    alpha.description = "control weight";
    alpha.min = 0.0;
    alpha.min_exclusive = true;
    alpha.max = 1000.0;

    ParameterSpec beta = real_spec("beta", 1.1);
    beta.min = 1.0;
    beta.description = "gamma / gamma_min";

    ParameterSpec iterations;
    iterations.name = "iterations";
    iterations.type = ParamType::integer;
    iterations.default_value = 50LL;
    iterations.min = 1;
    iterations.max = 1000;

    ParameterSpec method;
    method.name = "method";
    method.type = ParamType::string;
    method.default_value = std::string("approximate");
    method.choices = {"approximate", "exact"};

    ParameterSpec verbose;
    verbose.name = "verbose";
    verbose.type = ParamType::boolean;
    verbose.default_value = false;

    ParameterSpec frequencies;
    frequencies.name = "frequencies";
    frequencies.type = ParamType::real_list;
    frequencies.default_value = std::vector<double>{};
    frequencies.unit = "rad/s";
    frequencies.min = 0.0;

    ParameterSpec weight;
    weight.name = "weight";
    weight.type = ParamType::transfer_function;
    weight.default_value = TransferFunction{{1.0}, {1.0}};

    return {alpha, beta, iterations, method, verbose, frequencies, weight};
}

std::vector<ParameterSpec> pair_specs() {
    ParameterSpec position = real_spec("position");
    position.unit = "m";
    position.min = 0.0;
    position.max = 1.0;
    return {position};
}

const char* kSample = R"(# sample run
[structure]
plugin = "beam_modal"
length = 1.0

[controller]
plugin = "coprime"
alpha = 30
beta = 1.5
method = "exact"
weight = {num = [10], den = [0.03, 1]}

[[actuator]]
position = 0.2

[[actuator]]
position = 0.35
)";

template <class F>
ConfigError expect_config_error(F&& f) {
    try {
        f();
    } catch (const ConfigError& e) {
        return e;
    }
    ADD_FAILURE() << "expected a ConfigError";
    return ConfigError({}, "", "", "");
}

}  // namespace

// ---- loading ----------------------------------------------------------------------------------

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

TEST_F(ConfigTest, AnEndlessOrHugeFileIsRefusedAtOnce) {
    const ConfigError e = expect_config_error([] { Config::load("/dev/zero"); });
    EXPECT_NE(e.problem().find("larger than 1 MiB"), std::string::npos) << e.problem();
    std::string big = "[controller]\nalpha = 1\n";
    big += "# " + std::string(1u << 20, 'x') + "\n";
    const ConfigError b = expect_config_error([&] { load(big); });
    EXPECT_NE(b.problem().find("larger than 1 MiB"), std::string::npos) << b.problem();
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

// ---- edit distance --------------------------------------------------------------------------------------

TEST(EditDistance, Basics) {
    using flexloc::engine::closest_match;
    using flexloc::engine::edit_distance;
    EXPECT_EQ(edit_distance("alpha", "alpha"), 0);
    EXPECT_EQ(edit_distance("alhpa", "alpha"), 1);  // transposition
    EXPECT_EQ(edit_distance("Alpha", "alpha"), 0);  // case-insensitive
    EXPECT_EQ(edit_distance("", "abc"), 3);
    EXPECT_EQ(edit_distance("kitten", "sitting"), 3);
    EXPECT_EQ(closest_match("contoller", {"structure", "controller"}), "controller");
    EXPECT_EQ(closest_match("xy", {"ab", "cd"}), "");
    EXPECT_EQ(closest_match("zzzzzz", {"alpha", "beta"}), "");
}
