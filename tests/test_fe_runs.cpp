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
    // Table 6.8's weights (alpha = 1e4, W_sn = 1e-5) make the coprime closed loop badly scaled
    // (||A_c|| ~ 8e6, plant B2 ~ 4e-3 next to C2 ~ 9e4). Before h2_squared_block_triangular balanced
    // its block-triangular A, J carried ~6e-7 relative rounding between designs 1e-9 m apart and
    // this check failed at 4e-3; balanced, J's second differences are ~1e-10 relative and the
    // central FD agrees to ~1e-7 (measured 6.6e-8, 4.9e-7, 9.4e-8 norm-wise at the three points).
    // The limit is the 1e-5 for the PZT beam.
    for (const char* x : {"0.15,0.6", "0.2,0.75", "0.45,0.8"}) {
        const auto r = run_cli(std::string("check-gradient configs/thesis/beam_pzt_6_3.toml --json --tolerance 1e-5 --x ") + x);
        ASSERT_EQ(r.exit_code, 0) << x << "\n" << r.out << r.err;
        EXPECT_LE(r.json()["normwise_rel_error"].get<double>(), 1e-5) << x;
    }
    // At the optimum (0.28299, 0.62045) |g| ~ 6 is ~2e-4 of the start's, so a relative error means
    // little there: each component's |analytic - FD| must stay below 1e-5 of the start's gradient
    // norm (~2.9e4; measured 4.8e-3 and 5.1e-4, the FD's own uncertainty 2.8e-2 and 2.2e-3).
    {
        const auto start = run_cli("check-gradient configs/thesis/beam_pzt_6_3.toml --json --x 0.15,0.6").json();
        double scale = 0.0;
        for (const auto& c : start["components"]) scale = std::hypot(scale, c["analytic"].get<double>());
        const auto r = run_cli("check-gradient configs/thesis/beam_pzt_6_3.toml --json --x 0.28299,0.62045");
        for (const auto& c : r.json()["components"])
            EXPECT_LE(c["abs_error"].get<double>(), 1e-5 * scale) << c["variable"].get<std::string>();
    }
    // The same structure with a larger sensor-noise weight or a smaller alpha is smoother still.
    for (const char* change : {"weights.sensor_noise=1e-3", "controller.alpha=1e2"})
        for (const char* x : {"0.15,0.6", "0.28299,0.62045"}) {
            const auto r = run_cli(std::string("check-gradient configs/thesis/beam_pzt_6_3.toml --json --tolerance 1e-5 --set ") + change + " --x " + x);
            ASSERT_EQ(r.exit_code, 0) << change << " " << x << "\n" << r.out << r.err;
            EXPECT_LE(r.json()["normwise_rel_error"].get<double>(), 1e-5) << change << " " << x;
        }
}

