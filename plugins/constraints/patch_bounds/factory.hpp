// The patch_bounds constraint plugin: declared parameters and factory (the set itself lives in
// plugins/constraints/common/pzt_constraints.hpp).
#pragma once

#include "layout.hpp"

#include "flexloc/plugin.hpp"

#include <memory>
#include <vector>

namespace flexloc::constraints {
/// The layout keys and the margin from the edges.
struct PatchBoundsOptions {
    LayoutOptions layout;
    double margin = 0.01;
};
Options<PatchBoundsOptions> patch_bounds_options();
std::unique_ptr<ConstraintSet> make_patch_bounds(const ConstraintSetup& setup);
}  // namespace flexloc::constraints
