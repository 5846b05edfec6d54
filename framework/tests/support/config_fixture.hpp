// Shared by the tests of the engine's config units (test_config*.cpp): a fixture writing TOML
// files to a per-test temp directory, sample plugin declarations and a sample run file.
#pragma once

#include "flexloc/engine/config.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>
#include <unistd.h>
#include <vector>

namespace flexloc::test_support {

// The names every config test uses, for `using namespace flexloc::test_support;`.
using flexloc::ConfigError;
using flexloc::ParameterSet;
using flexloc::ParameterSpec;
using flexloc::ParamType;
using flexloc::TransferFunction;
using flexloc::engine::Config;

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

inline ParameterSpec real_spec(std::string name, flexloc::ParameterValue def = {}) {
    ParameterSpec spec;
    spec.name = std::move(name);
    spec.type = ParamType::real;
    spec.default_value = std::move(def);
    return spec;
}

// A controller plugin's declarations, as a plugin would write them.
inline std::vector<ParameterSpec> controller_specs() {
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

inline std::vector<ParameterSpec> pair_specs() {
    ParameterSpec position = real_spec("position");
    position.unit = "m";
    position.min = 0.0;
    position.max = 1.0;
    return {position};
}

inline const char* const kSample = R"(# sample run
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

}  // namespace flexloc::test_support
