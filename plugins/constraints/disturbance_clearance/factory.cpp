#include "factory.hpp"

#include "pzt_constraints.hpp"

namespace flexloc::constraints {
Options<LayoutFactors> disturbance_clearance_options() {
    return layout_factor_options(
        "p_x", "x: distance from a patch edge to a disturbance is at least the patch size over this", "p_y",
        "y (plates): distance from a patch edge to a disturbance is at least the patch size over this");
}
std::unique_ptr<ConstraintSet> make_disturbance_clearance(const ConstraintSetup& setup) {
    const LayoutFactors o = disturbance_clearance_options().read(setup.parameters);
    return std::make_unique<WithElementCounts<DisturbanceClearance>>(read_layout(setup, o.layout, true), o.x, o.y);
}
}  // namespace flexloc::constraints
