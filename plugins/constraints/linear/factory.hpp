// The linear constraint plugin: declared parameters and factory (the set itself lives in
// plugins/constraints/common/pzt_constraints.hpp).
#pragma once

#include "flexloc/plugin.hpp"

#include <memory>
#include <vector>

namespace flexloc::constraints {
struct LinearOptions {
    std::vector<double> A, b;  ///< row-major m x n coefficients, m right-hand sides
};
Options<LinearOptions> linear_options();
std::unique_ptr<ConstraintSet> make_linear(const ConstraintSetup& setup);
}  // namespace flexloc::constraints
