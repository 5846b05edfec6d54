// flexloc SDK: refusing a model too large for the machine before building it.
//
// A structure plugin estimates the memory one evaluation of its model needs from the config alone
// (mesh size, DOFs, dense matrices) and calls require_model_fits before it allocates anything:
// `elements_x = 1000000000` is then a config error naming the key and the estimate, in
// microseconds, rather than minutes of allocation that end in std::bad_alloc.
#pragma once

#include "flexloc/parameters.hpp"

#include <cstdint>
#include <string>

namespace flexloc {

/// The memory a model may plan to use, in bytes: the machine's physical memory, lowered by the
/// process limits RLIMIT_AS and RLIMIT_DATA and by a cgroup memory limit when one is set.
std::uint64_t memory_budget_bytes();

/// "3.6 GB", "512 MB", "12 kB": bytes in decimal units, 2-3 significant digits.
std::string format_bytes(double bytes);

/// "" when `estimated_bytes` fits in memory_budget_bytes(), else the problem text of the config
/// error: the estimate, `what` it is made of (e.g. "a plate mesh of 1e9 x 8 elements, 2.7e10
/// DOFs") and the budget. A NaN or infinite estimate does not fit.
std::string model_size_problem(double estimated_bytes, const std::string& what);

/// Throws a ConfigError about `key` of `section` when `estimated_bytes` exceeds
/// memory_budget_bytes(), with model_size_problem's text; `fix` says what to reduce.
void require_model_fits(const ParameterSet& section, const std::string& key, double estimated_bytes,
                        const std::string& what, const std::string& fix);

}  // namespace flexloc
