#include "factory.hpp"

#include "pzt_constraints.hpp"

namespace flexloc::constraints {
Options<PatchBoundsOptions> patch_bounds_options() {
    Options<PatchBoundsOptions> o;
    o.include(&PatchBoundsOptions::layout, layout_options());
    o.real("margin", &PatchBoundsOptions::margin, "side length",
           "distance kept from the structure's edges, as a fraction of its side length (epsilon)")
        .at_least(0.0);
    return o;
}
std::unique_ptr<ConstraintSet> make_patch_bounds(const ConstraintSetup& setup) {
    const PatchBoundsOptions o = patch_bounds_options().read(setup.parameters);
    return std::make_unique<WithElementCounts<PatchBounds>>(read_layout(setup, o.layout, false), o.margin);
}
}  // namespace flexloc::constraints
