// Rectangular ACM plate element (2.22)-(2.29): 4 nodes, DOFs [w, theta_x = dw/dy, theta_y = -dw/dx]
// per node, half side lengths a (x) and b (y), xi = x/a, eta = y/b about the centre.
// Written on the scalar type T so that d/da and d/db come from forward AD (Eigen AutoDiff).
//
// Note: (2.25) prints the third shape function with +a/8, which makes that DOF +dw/dx; with
// theta_y = -dw/dx (as (2.22) defines it) the sign is -a/8. Frequencies do not depend on it,
// PZT couplings and slopes do.
#pragma once

#include <Eigen/Core>

#include <array>

namespace flexloc::fe {

constexpr std::array<double, 4> kAcmNodeXi = {-1.0, 1.0, 1.0, -1.0};
constexpr std::array<double, 4> kAcmNodeEta = {-1.0, -1.0, 1.0, 1.0};

/// Shape functions and their second derivatives in (xi, eta) at one point: rows
/// 0: N, 1: N_xixi, 2: N_etaeta, 3: N_xieta; 12 columns in DOF order.
template <class T>
Eigen::Matrix<T, 4, 12> acm_shape(double xi, double eta, const T& a, const T& b) {
    Eigen::Matrix<T, 4, 12> s;
    for (int i = 0; i < 4; ++i) {
        const double xi_i = kAcmNodeXi[i], eta_i = kAcmNodeEta[i];
        const double A = 1 + xi_i * xi, B = 1 + eta_i * eta, C = 2 + xi_i * xi + eta_i * eta - xi * xi - eta * eta;
        // w
        s(0, 3 * i) = T(A * B * C / 8);
        s(1, 3 * i) = T(B * (2 * xi_i * (xi_i - 2 * xi) - 2 * A) / 8);
        s(2, 3 * i) = T(A * (2 * eta_i * (eta_i - 2 * eta) - 2 * B) / 8);
        s(3, 3 * i) = T((xi_i * eta_i * C + xi_i * B * (eta_i - 2 * eta) + A * eta_i * (xi_i - 2 * xi)) / 8);
        // theta_x = dw/dy: (b/8) A g(eta), g = (eta_i + eta)(eta^2 - 1)
        const double g = (eta_i + eta) * (eta * eta - 1), g1 = 2 * eta_i * eta + 3 * eta * eta - 1, g2 = 2 * eta_i + 6 * eta;
        s(0, 3 * i + 1) = b * (A * g / 8);
        s(1, 3 * i + 1) = T(0);
        s(2, 3 * i + 1) = b * (A * g2 / 8);
        s(3, 3 * i + 1) = b * (xi_i * g1 / 8);
        // theta_y = -dw/dx: -(a/8) f(xi) B, f = (xi_i + xi)(xi^2 - 1)
        const double f = (xi_i + xi) * (xi * xi - 1), f1 = 2 * xi_i * xi + 3 * xi * xi - 1, f2 = 2 * xi_i + 6 * xi;
        s(0, 3 * i + 2) = -a * (f * B / 8);
        s(1, 3 * i + 2) = -a * (f2 * B / 8);
        s(2, 3 * i + 2) = T(0);
        s(3, 3 * i + 2) = -a * (f1 * eta_i / 8);
    }
    return s;
}

inline const std::array<double, 4>& gauss4_points() {
    static const std::array<double, 4> p = {-0.8611363115940526, -0.3399810435848563, 0.3399810435848563,
                                            0.8611363115940526};
    return p;
}
inline const std::array<double, 4>& gauss4_weights() {
    static const std::array<double, 4> w = {0.3478548451374538, 0.6521451548625461, 0.6521451548625461,
                                            0.3478548451374538};
    return w;
}


/// K_e = ab int B' D B (2.28) with D the 3x3 bending rigidity (h^3/12 times (2.29) for an
/// isotropic plate; curvature order [w_xx, w_yy, 2 w_xy]); M_e = rho_h ab int N' N (2.27).
/// 4x4 Gauss points integrate both exactly (N is cubic in each direction).
template <class T>
void acm_element(const T& a, const T& b, const Eigen::Matrix3d& D, double rho_h, Eigen::Matrix<T, 12, 12>& K,
                 Eigen::Matrix<T, 12, 12>& M) {
    K.setZero();
    M.setZero();
    for (int p = 0; p < 4; ++p) {
        for (int q = 0; q < 4; ++q) {
            const double weight = gauss4_weights()[p] * gauss4_weights()[q];
            const Eigen::Matrix<T, 4, 12> s = acm_shape<T>(gauss4_points()[p], gauss4_points()[q], a, b);
            Eigen::Matrix<T, 3, 12> B;
            B.row(0) = s.row(1) / (a * a);
            B.row(1) = s.row(2) / (b * b);
            B.row(2) = s.row(3) * T(2.0) / (a * b);
            const Eigen::Matrix<T, 3, 3> Dt = D.cast<T>();
            K += (B.transpose() * Dt * B) * (a * b * T(weight));
            M += (s.row(0).transpose() * s.row(0)) * (a * b * T(weight * rho_h));
        }
    }
}

/// PZT coupling of one element (2.32) with the lever arm z: a patch voltage V gives the moments
/// z e31 V, z e32 V per unit length, i.e. the nodal loads z int (e31 N_xx + e32 N_yy) dA per volt.
template <class T>
Eigen::Matrix<T, 12, 1> acm_coupling(const T& a, const T& b, double e31, double e32, double lever_arm) {
    Eigen::Matrix<T, 12, 1> k = Eigen::Matrix<T, 12, 1>::Zero();
    for (int p = 0; p < 4; ++p)
        for (int q = 0; q < 4; ++q) {
            const double weight = gauss4_weights()[p] * gauss4_weights()[q];
            const Eigen::Matrix<T, 4, 12> s = acm_shape<T>(gauss4_points()[p], gauss4_points()[q], a, b);
            k += (s.row(1).transpose() * T(e31) / (a * a) + s.row(2).transpose() * T(e32) / (b * b)) *
                 (a * b * T(weight * lever_arm));
        }
    return k;
}

}  // namespace flexloc::fe
