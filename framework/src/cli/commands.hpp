#pragma once

#include <string>
#include <vector>

namespace flexloc::cli {

inline constexpr const char* kVersion = "0.1.0";

// Exit codes: 0 success; 1 runtime error; 2 usage or config error; 3 numerical failure;
// 4 check-gradient beyond tolerance.
inline constexpr int kExitError = 1, kExitUsage = 2, kExitConfig = 2, kExitNumerical = 3, kExitGradient = 4;

struct Options {
    std::string executable;
    std::string config;
    std::vector<std::string> overrides;
    std::string x;
    std::string output;
    bool json = false;
    bool tables = false;
    double step = 0.0;
    double tolerance = 1e-6;
};

int cmd_plugins(const Options& opt);
int cmd_validate(const Options& opt);
int cmd_eval(const Options& opt);
int cmd_run(const Options& opt);
int cmd_check_gradient(const Options& opt);
int cmd_modes(const Options& opt);

}  // namespace flexloc::cli
