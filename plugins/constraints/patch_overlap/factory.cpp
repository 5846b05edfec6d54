#include "factory.hpp"

#include "pzt_constraints.hpp"

namespace flexloc::constraints {
Options<LayoutFactors> patch_overlap_options() {
    return layout_factor_options(
        "n_x", "x: patches must be apart by at least the patch size over this in some direction", "n_y",
        "y (plates): patches must be apart by at least the patch size over this in some direction");
}
std::unique_ptr<ConstraintSet> make_patch_overlap(const ConstraintSetup& setup) {
    const LayoutFactors o = patch_overlap_options().read(setup.parameters);
    return std::make_unique<WithElementCounts<PatchOverlap>>(read_layout(setup, o.layout, true), o.x, o.y);
}
}  // namespace flexloc::constraints
