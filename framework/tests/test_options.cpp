// flexloc::Options (options.hpp): an option declared once, bound to the member it fills; the
// declarations as the host validates them (engine::Config) and the struct read back.
#include "flexloc/engine/config.hpp"
#include "flexloc/options.hpp"

#include <gtest/gtest.h>

#include <climits>
#include <string>

using flexloc::ConfigError;
using flexloc::Options;
using flexloc::ParameterSet;
using flexloc::ParameterSpec;
using flexloc::ParamType;
using flexloc::TransferFunction;
using flexloc::engine::Config;

namespace {

enum class Mode { fast, careful };

struct Inner {
    double gap = 0.25;
    std::vector<double> sizes = {1.0, 2.0};
};

struct Settings {
    double alpha = 0.3;
    double step = 0.1;
    double min_step = 1e-9;
    int count = 7;
    long long seed = 1LL << 40;
    bool verbose = true;
    std::string method = "lbfgs";
    Mode mode = Mode::careful;
    TransferFunction weight{{2.0}, {0.5, 1.0}};
    double position = 0.0;  // required: never defaulted
    Inner inner{0.75, {3.0}};  // the outer initializer, not Inner{}, gives the defaults
};

Options<Inner> inner_options() {
    Options<Inner> o;
    o.real("gap", &Inner::gap, "m", "a gap").at_least(0.0);
    o.real_list("sizes", &Inner::sizes, "m", "sizes").above(0.0);
    return o;
}

Options<Settings> settings_options() {
    Options<Settings> o;
    o.real("alpha", &Settings::alpha, "", "a fraction").in_open(0.0, 0.5);
    o.real("step", &Settings::step, "m", "first step").above(0.0).at_most(1.0);
    o.real("min_step", &Settings::min_step, "m", "smallest step").above(0.0);
    o.integer("count", &Settings::count, "a count").in(1, 100);
    o.integer("seed", &Settings::seed, "a 64-bit seed").at_least(0);
    o.boolean("verbose", &Settings::verbose, "talk");
    o.string("method", &Settings::method, "how").one_of({"lbfgs", "newton"});
    o.choice("mode", &Settings::mode, {{"fast", Mode::fast}, {"careful", Mode::careful}}, "pace");
    o.transfer_function("weight", &Settings::weight, "", "a weight");
    o.real("position", &Settings::position, "m", "where").required().below(2.0);
    o.include(&Settings::inner, inner_options());
    o.check("min_step", [](const Settings& s) { return s.min_step < s.step; }, "must be smaller than step",
            "use e.g. 1e-9");
    return o;
}

const ParameterSpec& spec_named(const std::vector<ParameterSpec>& specs, const std::string& name) {
    for (const ParameterSpec& s : specs)
        if (s.name == name) return s;
    throw std::runtime_error("no spec " + name);
}

// The [solver] section of `toml` validated against the options' declarations, as the host does.
ParameterSet validated(const std::string& toml) {
    return Config::parse(toml, "case.toml").parameters("solver", settings_options().specs());
}

std::string config_error(const std::string& toml) {
    try {
        (void)settings_options().read(validated(toml));
    } catch (const ConfigError& e) {
        return e.what();
    }
    return "";
}

}  // namespace

TEST(Options, DefaultsComeFromTheMemberInitializers) {
    const std::vector<ParameterSpec> specs = settings_options().specs();
    ASSERT_EQ(specs.size(), 12u);
    EXPECT_EQ(std::get<double>(spec_named(specs, "alpha").default_value), 0.3);
    EXPECT_EQ(std::get<long long>(spec_named(specs, "count").default_value), 7);  // an int member, declared as a 64-bit integer
    EXPECT_EQ(std::get<long long>(spec_named(specs, "seed").default_value), 1LL << 40);
    EXPECT_EQ(std::get<bool>(spec_named(specs, "verbose").default_value), true);
    EXPECT_EQ(std::get<std::string>(spec_named(specs, "method").default_value), "lbfgs");
    EXPECT_EQ(std::get<std::string>(spec_named(specs, "mode").default_value), "careful");
    EXPECT_EQ(spec_named(specs, "mode").choices, (std::vector<std::string>{"fast", "careful"}));
    EXPECT_EQ(std::get<TransferFunction>(spec_named(specs, "weight").default_value).den, (std::vector<double>{0.5, 1.0}));
    EXPECT_TRUE(spec_named(specs, "position").required());
    // Included options: Settings' initializer of `inner`, not Inner's own.
    EXPECT_EQ(std::get<double>(spec_named(specs, "gap").default_value), 0.75);
    EXPECT_EQ(std::get<std::vector<double>>(spec_named(specs, "sizes").default_value), std::vector<double>{3.0});
    EXPECT_EQ(spec_named(specs, "gap").unit, "m");
    EXPECT_EQ(spec_named(specs, "count").type, ParamType::integer);
}

TEST(Options, BoundsInclusiveAndExclusiveOnBothSides) {
    const std::vector<ParameterSpec> specs = settings_options().specs();
    const ParameterSpec& alpha = spec_named(specs, "alpha");
    EXPECT_TRUE(alpha.min_exclusive && alpha.max_exclusive);
    const ParameterSpec& step = spec_named(specs, "step");
    EXPECT_TRUE(step.min_exclusive);
    EXPECT_FALSE(step.max_exclusive);
    const ParameterSpec& count = spec_named(specs, "count");
    EXPECT_FALSE(count.min_exclusive || count.max_exclusive);
    EXPECT_EQ(*count.min, 1.0);
    EXPECT_EQ(*count.max, 100.0);

    const std::string base = "[solver]\nposition = 1.0\n";
    EXPECT_EQ(config_error(base + "alpha = 0.49\n"), "");
    EXPECT_NE(config_error(base + "alpha = 0.5\n").find("must be < 0.5"), std::string::npos);
    EXPECT_NE(config_error(base + "alpha = 0.5\n").find("(0, 0.5)"), std::string::npos);  // the expected range
    EXPECT_NE(config_error(base + "alpha = 0\n").find("must be > 0"), std::string::npos);
    EXPECT_EQ(config_error(base + "step = 1.0\n"), "");  // closed upper end
    EXPECT_NE(config_error(base + "step = 1.5\n").find("must be <= 1"), std::string::npos);
    EXPECT_EQ(config_error(base + "count = 100\n"), "");
    EXPECT_NE(config_error(base + "count = 0\n").find("must be >= 1"), std::string::npos);
    EXPECT_NE(config_error(base + "count = 101\n").find("must be <= 100"), std::string::npos);
    EXPECT_NE(config_error("[solver]\nposition = 2\n").find("must be < 2"), std::string::npos);  // integer value, real key
    EXPECT_NE(config_error(base + "sizes = [1.0, 0.0]\n").find("entry 2"), std::string::npos);
}

TEST(Options, ExclusiveBoundsOfAnInteger) {
    struct Count {
        long long n = 0;
    };
    Options<Count> o;
    o.integer("n", &Count::n, "").above(-1).below(100);
    const auto specs = o.specs();
    const auto check = [&](const std::string& value) {
        return Config::parse("[s]\nn = " + value + "\n", "c.toml").parameters("s", specs).integer("n");
    };
    EXPECT_EQ(check("99"), 99);
    EXPECT_EQ(check("0"), 0);
    EXPECT_THROW(check("100"), ConfigError);
    EXPECT_THROW(check("-1"), ConfigError);
}

TEST(Options, ReadFillsTheStructAndMapsChoices) {
    const Settings s = settings_options().read(validated(
        "[solver]\nalpha = 0.2\ncount = 3\nseed = 5000000000\nverbose = false\nmethod = \"newton\"\nmode = \"fast\"\n"
        "weight = 4\nposition = 1.5\ngap = 0.5\nsizes = 2.0\n"));
    EXPECT_EQ(s.alpha, 0.2);
    EXPECT_EQ(s.count, 3);
    EXPECT_EQ(s.seed, 5000000000LL);
    EXPECT_FALSE(s.verbose);
    EXPECT_EQ(s.method, "newton");
    EXPECT_EQ(s.mode, Mode::fast);
    EXPECT_EQ(s.weight.num, std::vector<double>{4.0});
    EXPECT_EQ(s.position, 1.5);
    EXPECT_EQ(s.inner.gap, 0.5);
    EXPECT_EQ(s.inner.sizes, std::vector<double>{2.0});
    EXPECT_EQ(s.step, 0.1);  // not given: the default
}

TEST(Options, AKeyTheSetDoesNotHoldKeepsItsDefaultUnlessRequired) {
    ParameterSet set("solver", {"case.toml", 3});
    set.set("position", 0.5);
    const Settings s = settings_options().read(set);
    EXPECT_EQ(s.alpha, 0.3);
    EXPECT_EQ(s.inner.gap, 0.75);
    EXPECT_EQ(s.position, 0.5);
    try {
        (void)settings_options().read(ParameterSet("solver", {"case.toml", 3}));
        ADD_FAILURE() << "a missing required key was accepted";
    } catch (const ConfigError& e) {
        EXPECT_EQ(e.key(), "solver.position");
        EXPECT_EQ(e.where().line, 3);
    }
}

TEST(Options, IntMemberRefusesA64BitValueBeyondInt) {
    const std::string e = config_error("[solver]\nposition = 1.0\ncount = 5000000000\n");
    // the declared range (<= 100) is checked on the 64-bit value first
    EXPECT_NE(e.find("must be <= 100"), std::string::npos) << e;
    ParameterSet set("solver", {"case.toml", 1});
    set.set("position", 1.0);
    set.set("count", static_cast<long long>(INT_MAX) + 1, flexloc::SourceLocation{"case.toml", 4, 1});
    try {
        (void)settings_options().read(set);
        ADD_FAILURE() << "an int member took 2^31";
    } catch (const ConfigError& error) {
        EXPECT_EQ(error.key(), "solver.count");
        EXPECT_NE(std::string(error.what()).find("32-bit"), std::string::npos) << error.what();
    }
}

TEST(Options, CustomCheckNamesTheKeyFileAndLine) {
    const std::string toml = "[solver]\nposition = 1.0\nstep = 0.01\nmin_step = 0.02\n";
    try {
        (void)settings_options().read(validated(toml));
        ADD_FAILURE() << "min_step > step accepted";
    } catch (const ConfigError& e) {
        EXPECT_EQ(e.key(), "solver.min_step");
        EXPECT_EQ(e.where().file, "case.toml");
        EXPECT_EQ(e.where().line, 4);
        EXPECT_EQ(e.problem(), "must be smaller than step");
        EXPECT_EQ(e.fix(), "use e.g. 1e-9");
    }
    EXPECT_EQ(config_error("[solver]\nposition = 1.0\nstep = 0.01\nmin_step = 0.001\n"), "");
}

TEST(Options, InconsistentDeclarationsArePluginBugs) {
    struct Bad {
        double x = 2.0;
        bool flag = false;
        std::string word = "c";
        Mode mode = static_cast<Mode>(7);
    };
    auto plugin_bug = [](const Options<Bad>& o, const std::string& needle) {
        try {
            (void)o.specs();
            ADD_FAILURE() << "accepted: " << needle;
        } catch (const ConfigError&) {
            ADD_FAILURE() << "a declaration problem reported as the user's";
        } catch (const flexloc::Error& e) {
            const std::string what = e.what();
            EXPECT_NE(what.find("plugin bug"), std::string::npos) << what;
            EXPECT_NE(what.find(needle), std::string::npos) << what;
        }
    };
    {
        Options<Bad> o;
        o.real("x", &Bad::x, "", "").in(0.0, 1.0);
        plugin_bug(o, "default 2 outside its range");
    }
    {
        Options<Bad> o;
        o.real("x", &Bad::x, "", "").below(2.0);
        plugin_bug(o, "default 2 outside its range");
    }
    {
        Options<Bad> o;
        o.boolean("flag", &Bad::flag, "").at_least(0.0);
        plugin_bug(o, "only numbers can have one");
    }
    {
        Options<Bad> o;
        o.real("x", &Bad::x, "", "").one_of({"a"});
        plugin_bug(o, "only strings can have them");
    }
    {
        Options<Bad> o;
        o.string("word", &Bad::word, "").one_of({"a", "b"});
        plugin_bug(o, "none of its choices");
    }
    {
        Options<Bad> o;
        o.choice("mode", &Bad::mode, {{"fast", Mode::fast}}, "");
        plugin_bug(o, "none of its choices");
    }
    {
        Options<Bad> o;
        o.real("x", &Bad::x, "", "").in_open(1.0, 1.0);
        plugin_bug(o, "empty range");
    }
    {
        Options<Bad> o;
        o.real("x", &Bad::x, "", "");
        o.boolean("x", &Bad::flag, "");
        plugin_bug(o, "declared twice");
    }
}

TEST(Options, AnUnknownChoiceInAnUnvalidatedSetIsRefused) {
    // The host validates choices first; a plugin test building its own set gets an error, never a
    // silently kept default.
    ParameterSet set("solver", {"case.toml", 1});
    set.set("position", 1.0);
    set.set("mode", std::string("slow"), flexloc::SourceLocation{"case.toml", 2, 1});
    try {
        (void)settings_options().read(set);
        ADD_FAILURE() << "mode = \"slow\" accepted";
    } catch (const ConfigError& e) {
        EXPECT_EQ(e.key(), "solver.mode");
        EXPECT_EQ(e.where().line, 2);
    }
}
