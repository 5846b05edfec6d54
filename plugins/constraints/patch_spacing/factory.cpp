#include "factory.hpp"

#include "pzt_constraints.hpp"

namespace flexloc::constraints {
Options<LayoutFactors> patch_spacing_options() {
    return layout_factor_options("p_x", "x: gap between two separated patches is at least the patch size over this",
                                 "p_y", "y (plates): gap between two separated patches is at least the patch size over this");
}
std::unique_ptr<ConstraintSet> make_patch_spacing(const ConstraintSetup& setup) {
    const LayoutFactors o = patch_spacing_options().read(setup.parameters);
    return std::make_unique<WithElementCounts<PatchSpacing>>(read_layout(setup, o.layout, true), o.x, o.y);
}
}  // namespace flexloc::constraints
