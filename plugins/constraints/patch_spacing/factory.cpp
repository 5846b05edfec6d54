#include "factory.hpp"

#include "pzt_constraints.hpp"

namespace flexloc::constraints {
std::vector<ParameterSpec> patch_spacing_parameters() {
    auto p = layout_parameters();
    p.push_back(real_parameter("p_x", 3.0, "", "x: gap between two separated patches is at least the patch size over this", 0.0, true));
    p.push_back(real_parameter("p_y", 3.0, "", "y (plates): gap between two separated patches is at least the patch size over this", 0.0, true));
    return p;
}
std::unique_ptr<ConstraintSet> make_patch_spacing(const ConstraintSetup& setup) {
    const Layout layout = read_layout(setup, true);
    return std::make_unique<WithElementCounts<PatchSpacing>>(layout, setup.parameters.real("p_x"), setup.parameters.real("p_y"));
}
}  // namespace flexloc::constraints
