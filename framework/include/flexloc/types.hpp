// flexloc SDK: basic value types shared by every plugin.
//
// Every stage of the pipeline carries values together with their derivatives with respect to the
// design vector x (forward tangents), so gradients compose stage by stage and each stage can be
// checked alone against finite differences.
#pragma once

#include <Eigen/Dense>

#include <string>
#include <vector>

namespace flexloc {

using Mat = Eigen::MatrixXd;
using Vec = Eigen::VectorXd;

/// A value with its first derivatives with respect to each design variable:
/// `d[k]` is d(value)/d(x_k): n entries when requested (zeros, never none, if x-independent), else empty (plugin.hpp).
template <class T>
struct Differentiable {
    T value;
    std::vector<T> d;

    bool has_derivatives() const { return !d.empty(); }
};

using DMat = Differentiable<Mat>;
using DVec = Differentiable<Vec>;

/// Box bounds on the design vector.
struct Bounds {
    Vec lower;
    Vec upper;
};

}  // namespace flexloc
