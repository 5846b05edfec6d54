// Tests of the rate feedback example with the SDK's test helpers only: the controller's transfer
// function, a stable closed loop that damps the structure, and dJ/dx against finite differences
// on the host's pipeline. The structure is a small stand-in defined here (a simply supported beam
// by its exact modes), so the test needs no other plugin. Exit code 0 = passed.
#include "rate_feedback.hpp"

#include <flexloc/testing/plugin_checks.hpp>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <numbers>

namespace {

int failures = 0;

void expect(bool ok, const char* what, double value) {
    std::printf("%s %-50s %.9g\n", ok ? "ok  " : "FAIL", what, value);
    if (!ok) ++failures;
}

// Simply supported beam (EI = rhoA = L = 1), 3 modes, two collocated pairs at x, a disturbance
// at 0.35 and the displacement at 0.35 as performance output: phi_r(s) = sqrt(2) sin(r pi s).
class TestBeam : public flexloc::StructureModel {
public:
    std::vector<std::string> design_variables() const override { return {"pair1.x", "pair2.x"}; }
    flexloc::Vec initial_design() const override { return (flexloc::Vec(2) << 0.2, 0.7).finished(); }
    flexloc::Bounds design_bounds() const override { return {flexloc::Vec::Zero(2), flexloc::Vec::Ones(2)}; }
    flexloc::ModalPlant modal_plant(const flexloc::Vec& x, bool derivatives) const override {
        const int N = 3;
        auto phi = [](int r, double s) { return std::sqrt(2.0) * std::sin(r * std::numbers::pi * s); };
        auto dphi = [](int r, double s) { return std::sqrt(2.0) * r * std::numbers::pi * std::cos(r * std::numbers::pi * s); };
        flexloc::ModalPlant p;
        p.omega.value.resize(N);
        p.zeta = flexloc::Vec::Constant(N, 0.01);
        p.disturbance_input.value.resize(N, 1);
        p.control_input.value.resize(N, 2);
        p.error_output.value.resize(1, N);
        for (int r = 0; r < N; ++r) {
            p.omega.value[r] = std::pow((r + 1) * std::numbers::pi, 2);
            p.disturbance_input.value(r, 0) = phi(r + 1, 0.35);
            p.error_output.value(0, r) = phi(r + 1, 0.35);
            for (int j = 0; j < 2; ++j) p.control_input.value(r, j) = phi(r + 1, x[j]);
        }
        p.sensor_output.value = p.control_input.value.transpose();
        if (derivatives)
            for (int k = 0; k < 2; ++k) {
                flexloc::Mat d = flexloc::Mat::Zero(N, 2);
                for (int r = 0; r < N; ++r) d(r, k) = dphi(r + 1, x[k]);
                p.omega.d.push_back(flexloc::Vec::Zero(N));
                p.disturbance_input.d.push_back(flexloc::Mat::Zero(N, 1));
                p.control_input.d.push_back(d);
                p.sensor_output.d.push_back(d.transpose());
                p.error_output.d.push_back(flexloc::Mat::Zero(1, N));
            }
        return p;
    }
};

}  // namespace

int main() {
    const double k = 2.0, tau = 0.05;
    const rate_feedback::RateFeedback controller(k, tau);

    // C_K (s I - A_K)^-1 B_K = k / (tau s + 1) at s = 10 j, on each pair, none across pairs.
    const flexloc::ControllerMatrices K = controller.matrices(2, 0);
    const std::complex<double> s(0.0, 10.0);
    const std::complex<double> expected = k / (tau * s + 1.0);
    for (int i = 0; i < 2; ++i)
        for (int j = 0; j < 2; ++j) {
            const std::complex<double> g =
                K.CK.value(i, 0) * K.BK.value(0, j) / (s - K.AK.value(0, 0)) +
                K.CK.value(i, 1) * K.BK.value(1, j) / (s - K.AK.value(1, 1));
            expect(std::abs(g - (i == j ? expected : 0.0)) < 1e-12, "transfer function entry error", std::abs(g - (i == j ? expected : 0.0)));
        }

    const TestBeam beam;
    const flexloc::Vec x = beam.initial_design();
    const auto weighting = flexloc::testing::unit_weighting(beam, x);
    const flexloc::Evaluation e = flexloc::testing::evaluate_like_the_host(beam, weighting, controller, x, true);
    expect(e.closed_loop_stable && e.stability_margin < 0.0, "closed loop stable, max Re lambda", e.stability_margin);
    // A positive real controller on collocated pairs damps every mode: each complex closed-loop
    // pole has more damping than the beam's 1 % (J itself need not fall: it weighs u, too).
    double least_damping = 1.0;
    const Eigen::VectorXcd poles = e.closed_loop->A.eigenvalues();
    for (const std::complex<double>& p : poles)
        if (std::abs(p.imag()) > 1e-9) least_damping = std::min(least_damping, -p.real() / std::abs(p));
    expect(least_damping > 0.01, "least damping ratio of the closed loop (> 0.01)", least_damping);

    const auto gradient = flexloc::testing::check_evaluate_gradient(beam, weighting, controller, x);
    std::printf("%s", gradient.report.c_str());
    if (!gradient.passed) ++failures;

    std::printf("%s\n", failures == 0 ? "all passed" : "FAILED");
    return failures == 0 ? 0 : 1;
}
