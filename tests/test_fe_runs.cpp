// `flexloc run` on the finite-element thesis cases ends at a stationary point: converged, J below
// J0, and a gradient so small that its first-order change over the whole structure (|g| L) is
// below 0.1 % of J. Sec. 6.2 (plate_6_2, Fig. 6.28; ~5 s CPU) and Sec. 6.3 with the weights of
// Table 6.8 (beam_pzt_6_3, Figs. 6.36-6.37; < 1 s).
#include "cli_runner.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <unistd.h>

using flexloc::e2e::run_cli;

namespace {

nlohmann::json run(const std::string& config, const std::string& name) {
    const std::string out = std::string(FLEXLOC_BINARY_DIR) + "/tests/fe_run_" + name + "_" + std::to_string(::getpid());
    const auto r = run_cli("run " + config + " --no-plots -q --json -o '" + out + "'");
    EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
    return r.json();
}

double norm(const nlohmann::json& v) {
    double s = 0.0;
    for (const auto& e : v) s += e.get<double>() * e.get<double>();
    return std::sqrt(s);
}

void expect_stationary(const nlohmann::json& j, double length) {
    EXPECT_TRUE(j["converged"].get<bool>()) << j.dump(1);
    EXPECT_TRUE(j["closed_loop_stable"].get<bool>());
    EXPECT_LT(j["J"].get<double>(), j["J0"].get<double>());
    EXPECT_LT(norm(j["gradient"]) * length, 1e-3 * j["J"].get<double>()) << j["gradient"].dump() << " " << j["stop_reason"];
}

}  // namespace

TEST(FeRuns, Plate62Converges) {
    // measured: 13 iterations to (1.17658, 1.84150), J* = 320.2539 from 26916.9, |g| = 1.2e-3
    const auto j = run("configs/thesis/plate_6_2.toml", "plate_6_2");
    expect_stationary(j, 2.4);
    EXPECT_NEAR(j["x"][0].get<double>(), 1.1766, 2e-3);
    EXPECT_NEAR(j["x"][1].get<double>(), 1.8415, 2e-3);
    EXPECT_NEAR(j["J"].get<double>(), 320.2539, 1e-2);
}

TEST(FeRuns, BeamPzt63WithWeightsConverges) {
    // From the start (0.15, 0.6): a smooth local minimum at (0.28299, 0.62046), J* = 22608.84, |g| ~ 2
    // against 2.9e4 at the start; J grows quadratically in every direction around it (plate_fe and
    // beam_fe READMEs). Other starts reach lower minima (multi-start, beam_fe README).
    const auto j = run("configs/thesis/beam_pzt_6_3.toml", "beam_pzt_6_3");
    expect_stationary(j, 1.0);
    EXPECT_NEAR(j["x"][0].get<double>(), 0.28299, 1e-3);
    EXPECT_NEAR(j["x"][1].get<double>(), 0.62046, 1e-3);
    EXPECT_NEAR(j["J"].get<double>(), 22608.84, 0.05);
}

TEST(FeRuns, BeamPzt63GradientAtStartAndOptimum) {
    // With Table 6.8's weights J carries ~7e-8 relative rounding (alpha = 1e4 with W_sn = 1e-5:
    // J jumps by +-2e-3 between designs 1e-9 m apart), so differences cannot check its gradient
    // to 1e-6. The same structure, disturbance and weights with a larger sensor-noise weight or a
    // smaller alpha give a smooth J, and there the gradient checks (measured 1.4e-7 to 3.1e-7 with
    // the general closed-loop solver). The block-triangular Schur-coordinate path of the coprime
    // closed loop (issue 2 speed work) carries more rounding here, ~5e-10 relative in J (second
    // differences at 1e-6 m steps), which puts the central FD at (0.15, 0.6) 1.2e-6 off (analytic
    // unchanged to 3e-10). The limit is the 1e-5 for the PZT beam, with that margin.
    for (const char* change : {"weights.sensor_noise=1e-3", "controller.alpha=1e2"})
        for (const char* x : {"0.15,0.6", "0.28299,0.62045"}) {
            const auto r = run_cli(std::string("check-gradient configs/thesis/beam_pzt_6_3.toml --json --tolerance 1e-5 --set ") + change + " --x " + x);
            ASSERT_EQ(r.exit_code, 0) << change << " " << x << "\n" << r.out << r.err;
            EXPECT_LE(r.json()["normwise_rel_error"].get<double>(), 1e-5) << change << " " << x;
        }
}
