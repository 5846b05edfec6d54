// Test support shared by the FE structure plugins: every ModalPlant derivative against
// fourth-order central differences.
#pragma once

#include "flexloc/structure.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>

namespace flexloc::fe::testing_support {

inline double relative_difference(const Mat& a, const Mat& b) { return (a - b).norm() / std::max(a.norm(), 1e-300); }

/// Checks d(omega), d(control_input), d(disturbance_input), d(error_output), d(sensor_output) for
/// every design variable; relative Frobenius error per matrix below `tolerance`. Returns the worst.
inline double expect_plant_derivatives(const StructureModel& model, const Vec& x, double step, double tolerance) {
    const ModalPlant p = model.modal_plant(x, true);
    EXPECT_EQ(p.design_size(), x.size());
    double worst = 0.0;
    for (Eigen::Index k = 0; k < x.size(); ++k) {
        // Fourth-order central differences (-f(2h) + 8 f(h) - 8 f(-h) + f(-2h)) / 12h: truncation
        // O(h^4) stays small with h ~ 5e-4 L, while the rounding of the eigen solution (~1e-10
        // relative on these meshes) divided by h stays below 1e-6; a much smaller h adds noise.
        ModalPlant at[4];
        const double offsets[4] = {2, 1, -1, -2};
        for (int j = 0; j < 4; ++j) {
            Vec xj = x;
            xj(k) += offsets[j] * step;
            at[j] = model.modal_plant(xj, false);
            // A mode's sign is arbitrary (J does not depend on it); the model fixes it with a smooth
            // reference field, which a poorly resolved high mode may cross. Where a shifted mode
            // clearly points the other way (cosine < -0.5 against the base design's participations)
            // flip it back; rows that vanish at the base (a pair on a nodal line) are left alone.
            for (int r = 0; r < p.modes(); ++r) {
                Vec base(p.control_input.value.cols() + p.disturbance_input.value.cols());
                base << p.control_input.value.row(r).transpose(), p.disturbance_input.value.row(r).transpose();
                Vec shifted(base.size());
                shifted << at[j].control_input.value.row(r).transpose(), at[j].disturbance_input.value.row(r).transpose();
                const double scale = base.norm() * shifted.norm();
                if (scale > 0 && base.norm() > 1e-6 * (p.control_input.value.norm() + p.disturbance_input.value.norm()) &&
                    base.dot(shifted) < -0.5 * scale) {
                    at[j].control_input.value.row(r) *= -1;
                    at[j].disturbance_input.value.row(r) *= -1;
                    at[j].error_output.value.col(r) *= -1;
                    at[j].sensor_output.value.col(r) *= -1;
                }
            }
        }
        auto check = [&](const char* name, const Mat& analytic, auto member) {
            const Mat fd = (-member(at[0]) + 8 * member(at[1]) - 8 * member(at[2]) + member(at[3])) / (12 * step);
            // relative to the derivative, or to 1e-6 of the value per unit length where the
            // derivative vanishes (omega when no element changes size: FD rounding ~1e-13 / h)
            const double e = (analytic - fd).norm() / std::max(analytic.norm(), 1e-6 * member(p).norm());
            worst = std::max(worst, e);
            EXPECT_LT(e, tolerance) << name << ", design variable " << k;
        };
        check("omega", p.omega.d[k], [](const ModalPlant& q) -> Mat { return q.omega.value; });
        check("control_input", p.control_input.d[k], [](const ModalPlant& q) -> Mat { return q.control_input.value; });
        check("disturbance_input", p.disturbance_input.d[k],
              [](const ModalPlant& q) -> Mat { return q.disturbance_input.value; });
        check("error_output", p.error_output.d[k], [](const ModalPlant& q) -> Mat { return q.error_output.value; });
        check("sensor_output", p.sensor_output.d[k], [](const ModalPlant& q) -> Mat { return q.sensor_output.value; });
    }
    std::printf("    worst relative FD error at x = [");
    for (Eigen::Index k = 0; k < x.size(); ++k) std::printf("%s%.4g", k ? ", " : "", x(k));
    std::printf("]: %.2e\n", worst);
    return worst;
}

}  // namespace flexloc::fe::testing_support
