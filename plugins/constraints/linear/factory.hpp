// The linear constraint plugin: declared parameters and factory (the set itself lives in
// plugins/constraints/common/pzt_constraints.hpp).
#pragma once

#include "flexloc/plugin.hpp"

#include <memory>
#include <vector>

namespace flexloc::constraints {
std::vector<ParameterSpec> linear_parameters();
std::unique_ptr<ConstraintSet> make_linear(const ConstraintSetup& setup);
}  // namespace flexloc::constraints
