#include "flexloc/parameters.hpp"

#include <gtest/gtest.h>

#include <string>

using flexloc::ConfigError;
using flexloc::Error;
using flexloc::ParameterSet;
using flexloc::ParamType;
using flexloc::SourceLocation;
using flexloc::TransferFunction;

namespace {

ParameterSet sample() {
    ParameterSet set("controller", SourceLocation{"run.toml", 7, 1});
    set.set("alpha", 30.0, SourceLocation{"run.toml", 9, 1});
    set.set("iterations", 12LL);
    set.set("verbose", true);
    set.set("plugin_name", std::string("coprime"));
    set.set("positions", std::vector<double>{0.1, 0.2});
    set.set("weight", TransferFunction{{10.0}, {0.03, 1.0}}, SourceLocation{"run.toml", 11, 1});
    return set;
}

}  // namespace

TEST(ParameterSet, TypedGettersReturnStoredValues) {
    const ParameterSet set = sample();
    EXPECT_DOUBLE_EQ(set.real("alpha"), 30.0);
    EXPECT_EQ(set.integer("iterations"), 12);
    EXPECT_TRUE(set.boolean("verbose"));
    EXPECT_EQ(set.string("plugin_name"), "coprime");
    EXPECT_EQ(set.real_list("positions"), (std::vector<double>{0.1, 0.2}));
    EXPECT_EQ(set.transfer_function("weight").den, (std::vector<double>{0.03, 1.0}));
    EXPECT_EQ(set.section(), "controller");
}

TEST(ParameterSet, MissingNameIsPluginBugError) {
    const ParameterSet set = sample();
    try {
        (void)set.real("beta");
        FAIL() << "expected an Error";
    } catch (const ConfigError&) {
        FAIL() << "a missing parameter is a plugin bug, not a ConfigError";
    } catch (const Error& e) {
        const std::string text = e.what();
        EXPECT_NE(text.find("'beta'"), std::string::npos) << text;
        EXPECT_NE(text.find("[controller]"), std::string::npos) << text;
        EXPECT_NE(text.find("plugin bug"), std::string::npos) << text;
    }
}

TEST(ParameterSet, WrongTypeIsErrorNamingBothTypes) {
    const ParameterSet set = sample();
    try {
        (void)set.integer("alpha");
        FAIL() << "expected an Error";
    } catch (const Error& e) {
        const std::string text = e.what();
        EXPECT_NE(text.find("holds a real"), std::string::npos) << text;
        EXPECT_NE(text.find("read as a integer"), std::string::npos) << text;
    }
    EXPECT_THROW((void)set.string("verbose"), Error);
    EXPECT_THROW((void)set.transfer_function("positions"), Error);
}

TEST(ParameterSet, GivenAndWhere) {
    const ParameterSet set = sample();
    EXPECT_TRUE(set.given("alpha"));
    EXPECT_FALSE(set.given("iterations"));  // set without a location: a default
    EXPECT_TRUE(set.has("iterations"));
    EXPECT_FALSE(set.has("beta"));
    EXPECT_EQ(set.where("alpha").line, 9);
    // Not given: the section's location.
    EXPECT_EQ(set.where("iterations").line, 7);
    EXPECT_EQ(set.where("unknown").file, "run.toml");
}

TEST(ParameterSet, SetWithoutLocationForgetsPreviousLocation) {
    ParameterSet set = sample();
    set.set("alpha", 1.0);
    EXPECT_FALSE(set.given("alpha"));
    EXPECT_EQ(set.where("alpha").line, 7);
}

TEST(ParameterSet, ErrorCarriesLocationAndDottedKey) {
    const ParameterSet set = sample();
    const ConfigError e = set.error("alpha", "too large for this beam", "use alpha <= 10");
    EXPECT_EQ(e.where().file, "run.toml");
    EXPECT_EQ(e.where().line, 9);
    EXPECT_EQ(e.key(), "controller.alpha");
    EXPECT_EQ(std::string(e.what()), "run.toml:9: controller.alpha: too large for this beam (fix: use alpha <= 10)");
}

TEST(ParameterSet, ErrorInArrayEntrySection) {
    ParameterSet set("actuator[2]", SourceLocation{"run.toml", 20, 1});
    set.set("position", 1.5, SourceLocation{"run.toml", 21, 1});
    const ConfigError e = set.error("position", "off the beam", "0 < position < 1");
    EXPECT_EQ(e.key(), "actuator[2].position");
    EXPECT_EQ(e.where().line, 21);
}

TEST(ParamType, ToString) {
    EXPECT_STREQ(flexloc::to_string(ParamType::real), "real");
    EXPECT_STREQ(flexloc::to_string(ParamType::integer), "integer");
    EXPECT_STREQ(flexloc::to_string(ParamType::boolean), "boolean");
    EXPECT_STREQ(flexloc::to_string(ParamType::string), "string");
    EXPECT_STREQ(flexloc::to_string(ParamType::real_list), "real_list");
    EXPECT_STREQ(flexloc::to_string(ParamType::transfer_function), "transfer_function");
}

TEST(ParameterSet, IntegerAsIntRefusesWhatDoesNotFitInsteadOfWrapping) {
    ParameterSet set("structure", SourceLocation{"run.toml", 1, 1});
    set.set("elements_x", 4294967302LL, SourceLocation{"run.toml", 4, 1});  // 2^32 + 6 once acted as 6
    set.set("modes", 2147483648LL, SourceLocation{"run.toml", 5, 1});       // 2^31 once became -2^31
    set.set("lowest", -2147483648LL);
    set.set("highest", 2147483647LL);
    EXPECT_EQ(set.integer_as_int("lowest"), -2147483647 - 1);
    EXPECT_EQ(set.integer_as_int("highest"), 2147483647);
    for (const char* name : {"elements_x", "modes"}) {
        try {
            (void)set.integer_as_int(name);
            ADD_FAILURE() << name << " was narrowed silently";
        } catch (const ConfigError& e) {
            EXPECT_EQ(e.key(), std::string("structure.") + name);
            EXPECT_GT(e.where().line, 3);
            EXPECT_NE(e.problem().find(std::to_string(set.integer(name))), std::string::npos) << e.problem();
            EXPECT_NE(e.problem().find("32-bit"), std::string::npos) << e.problem();
        }
    }
}
