// The patch_bounds constraint plugin: declared parameters and factory (the set itself lives in
// plugins/constraints/common/pzt_constraints.hpp).
#pragma once

#include "flexloc/plugin.hpp"

#include <memory>
#include <vector>

namespace flexloc::constraints {
std::vector<ParameterSpec> patch_bounds_parameters();
std::unique_ptr<ConstraintSet> make_patch_bounds(const ConstraintSetup& setup);
}  // namespace flexloc::constraints
