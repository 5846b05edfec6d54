#include "factory.hpp"

#include "pzt_constraints.hpp"

namespace flexloc::constraints {
std::vector<ParameterSpec> patch_bounds_parameters() {
    auto p = layout_parameters();
    p.push_back(real_parameter("margin", 0.01, "side length",
                               "distance kept from the structure's edges, as a fraction of its side length (epsilon)",
                               0.0, false));
    return p;
}
std::unique_ptr<ConstraintSet> make_patch_bounds(const ConstraintSetup& setup) {
    const Layout layout = read_layout(setup, false);
    return std::make_unique<WithElementCounts<PatchBounds>>(layout, setup.parameters.real("margin"));
}
}  // namespace flexloc::constraints
