// Tests of the cantilever example with the SDK's test helpers only (no test framework): the
// frequencies against the exact clamped-free values, mass normalization, and every derivative
// of modal_plant against finite differences. Exit code 0 = passed.
#include "cantilever_beam.hpp"

#include <flexloc/testing/plugin_checks.hpp>

#include <cmath>
#include <cstdio>

namespace {

int failures = 0;

void expect_near(const char* what, double value, double expected, double relative_tolerance) {
    const double error = std::abs(value - expected) / std::abs(expected);
    const bool ok = error <= relative_tolerance;
    std::printf("%s %-40s %.9g (expected %.9g, relative error %.2e, tolerance %.0e)\n", ok ? "ok  " : "FAIL", what, value,
                expected, error, relative_tolerance);
    if (!ok) ++failures;
}

cantilever::Spec unit_beam() {
    cantilever::Spec spec;  // EI = rhoA = L = 1
    spec.modes = 4;
    spec.basis = 8;
    spec.pairs = {0.3, 0.8};
    spec.disturbances = {0.5};
    return spec;
}

}  // namespace

int main() {
    const cantilever::CantileverBeam beam(unit_beam());
    // omega_r = (beta_r L)^2 sqrt(EI / (rhoA L^4)) with beta_1 L = 1.8751040687, beta_2 L = 4.6940911330
    // (roots of cos(bL) cosh(bL) = -1). Ritz values lie above the exact ones; with 8 monomials the
    // first two agree to about 1e-9 and 1e-7, so 1e-6 leaves room for rounding.
    expect_near("omega_1 [rad/s]", beam.omega()[0], 1.8751040687 * 1.8751040687, 1e-6);
    expect_near("omega_2 [rad/s]", beam.omega()[1], 4.6940911330 * 4.6940911330, 1e-6);

    // Mass normalization int_0^L rhoA phi_r phi_s ds = delta_rs, by Simpson's rule on 2000 panels.
    for (int r = 0; r < 2; ++r)
        for (int s = r; s < 2; ++s) {
            const int panels = 2000;
            double sum = 0.0;
            for (int i = 0; i <= panels; ++i) {
                const double x = static_cast<double>(i) / panels;
                const double weight = (i == 0 || i == panels) ? 1.0 : (i % 2 ? 4.0 : 2.0);
                sum += weight * beam.shape(r, x) * beam.shape(s, x);
            }
            sum /= 3.0 * panels;
            const bool ok = std::abs(sum - (r == s ? 1.0 : 0.0)) < 1e-9;
            std::printf("%s int phi_%d phi_%d = %.3e\n", ok ? "ok  " : "FAIL", r + 1, s + 1, sum);
            if (!ok) ++failures;
        }
    // The clamped-free first mode, mass-normalized with rhoA L = 1, has |phi_1(L)| = 2.
    expect_near("|phi_1(L)|", std::abs(beam.shape(0, 1.0)), 2.0, 1e-6);

    const flexloc::Vec x = beam.initial_design();
    const auto derivatives = flexloc::testing::check_modal_plant_derivatives(beam, x);
    std::printf("%s", derivatives.report.c_str());
    if (!derivatives.passed) ++failures;
    // At a bound (the tip) the stencil moves inside the beam. (Not at the clamp: there every
    // slope vanishes like s, so any difference quotient is only O(h) accurate relative to it.)
    const auto at_tip = flexloc::testing::check_modal_plant_derivatives(beam, (flexloc::Vec(2) << 0.5, 1.0).finished());
    std::printf("%s", at_tip.report.c_str());
    if (!at_tip.passed) ++failures;

    std::printf("%s\n", failures == 0 ? "all passed" : "FAILED");
    return failures == 0 ? 0 : 1;
}
