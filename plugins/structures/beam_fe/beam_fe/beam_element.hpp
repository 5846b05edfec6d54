// Euler-Bernoulli beam element with Hermite shape functions (2.17)-(2.21), DOFs [v1 theta1 v2 theta2].
// Written once on the scalar type so that d/dl comes from forward AD (Eigen AutoDiff), Sec. 5.1.
// K_e = 2 EI / l^3 [...]: the thesis prints l^2 (DESIGN.md §2); EI / l^3 * 12 is the textbook value.
#pragma once

#include <Eigen/Core>

namespace flexloc::fe {

template <class T>
Eigen::Matrix<T, 4, 4> beam_element_stiffness(const T& l, double EI) {
    const T c = T(2.0 * EI) / (l * l * l);
    Eigen::Matrix<T, 4, 4> k;
    k << T(6), 3 * l, T(-6), 3 * l,  //
        3 * l, 2 * l * l, -3 * l, l * l,  //
        T(-6), -3 * l, T(6), -3 * l,  //
        3 * l, l * l, -3 * l, 2 * l * l;
    return k * c;
}

template <class T>
Eigen::Matrix<T, 4, 4> beam_element_mass(const T& l, double rhoA) {
    const T c = T(rhoA) * l / T(420.0);
    Eigen::Matrix<T, 4, 4> m;
    m << T(156), 22 * l, T(54), -13 * l,  //
        22 * l, 4 * l * l, 13 * l, -3 * l * l,  //
        T(54), 13 * l, T(156), -22 * l,  //
        -13 * l, -3 * l * l, -22 * l, 4 * l * l;
    return m * c;
}

}  // namespace flexloc::fe
