#include "factory.hpp"

#include "pzt_constraints.hpp"

namespace flexloc::constraints {
std::vector<ParameterSpec> disturbance_clearance_parameters() {
    auto p = layout_parameters();
    p.push_back(real_parameter("p_x", 3.0, "", "x: distance from a patch edge to a disturbance is at least the patch size over this", 0.0, true));
    p.push_back(real_parameter("p_y", 3.0, "", "y (plates): distance from a patch edge to a disturbance is at least the patch size over this", 0.0, true));
    return p;
}
std::unique_ptr<ConstraintSet> make_disturbance_clearance(const ConstraintSetup& setup) {
    const Layout layout = read_layout(setup, true);
    return std::make_unique<WithElementCounts<DisturbanceClearance>>(layout, setup.parameters.real("p_x"), setup.parameters.real("p_y"));
}
}  // namespace flexloc::constraints
