#include "factory.hpp"

#include "pzt_constraints.hpp"

namespace flexloc::constraints {
std::vector<ParameterSpec> patch_overlap_parameters() {
    auto p = layout_parameters();
    p.push_back(real_parameter("n_x", 3.0, "", "x: patches must be apart by at least the patch size over this in some direction", 0.0, true));
    p.push_back(real_parameter("n_y", 3.0, "", "y (plates): patches must be apart by at least the patch size over this in some direction", 0.0, true));
    return p;
}
std::unique_ptr<ConstraintSet> make_patch_overlap(const ConstraintSetup& setup) {
    const Layout layout = read_layout(setup, true);
    return std::make_unique<WithElementCounts<PatchOverlap>>(layout, setup.parameters.real("n_x"), setup.parameters.real("n_y"));
}
}  // namespace flexloc::constraints
