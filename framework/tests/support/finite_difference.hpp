// Central finite differences for checking analytic derivatives in tests.
#pragma once

#include "flexloc/types.hpp"

#include <algorithm>

namespace flexloc::test_support {

/// ||fd - analytic|| / (||fd|| + ||analytic||) where fd is the central difference of f along x_k.
/// f maps a design vector to a matrix (or a 1x1 matrix for scalars).
template <class F>
double fd_relative_error(F f, const Vec& x, int k, const Mat& analytic, double h = 1e-6) {
    Vec xp = x, xm = x;
    xp[k] += h;
    xm[k] -= h;
    const Mat fd = (f(xp) - f(xm)) / (2 * h);
    return (fd - analytic).norm() / std::max(1e-300, fd.norm() + analytic.norm());
}

inline Mat scalar(double v) { return Mat::Constant(1, 1, v); }

}  // namespace flexloc::test_support
