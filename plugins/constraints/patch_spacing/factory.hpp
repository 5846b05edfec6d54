// The patch_spacing constraint plugin: declared parameters and factory (the set itself lives in
// plugins/constraints/common/pzt_constraints.hpp).
#pragma once

#include "layout.hpp"

#include "flexloc/plugin.hpp"

#include <memory>
#include <vector>

namespace flexloc::constraints {
Options<LayoutFactors> patch_spacing_options();
std::unique_ptr<ConstraintSet> make_patch_spacing(const ConstraintSetup& setup);
}  // namespace flexloc::constraints
