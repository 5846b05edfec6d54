// `flexloc check-gradient` for the three coprime controllers at several points of the 6.1 beam.
#include "cli_runner.hpp"

#include <gtest/gtest.h>

using flexloc::e2e::run_cli;

namespace {
struct Point {
    const char* controller;
    const char* x;
};
class GradientCheck : public ::testing::TestWithParam<Point> {};
}  // namespace

TEST_P(GradientCheck, AnalyticMatchesFiniteDifferences) {
    const Point p = GetParam();
    const auto r = run_cli(std::string("check-gradient configs/thesis/beam_6_1.toml --json --set controller.plugin=") + p.controller +
                           " --x " + p.x);
    ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
    const auto j = r.json();
    EXPECT_LE(j["normwise_rel_error"].get<double>(), 1e-6);
    for (const auto& c : j["components"]) {
        // Every component to 1e-6 relative where the finite difference resolves it: J carries
        // ~1e-11 relative rounding (Riccati and Lyapunov solves), which limits a component 3700
        // times smaller than its neighbour (coprime_exact at x = 0.4, 0.55, next to a kink of
        // lambda_max) to 1e-5..1e-4 depending on the rounding pattern: Ridders' extrapolation
        // gave 3.6e-5 with the DTRSYL-based Gramians and 1.3e-4 with the Schur-coordinate ones
        // (whose analytic gradient equals the general path's to 1e-8 relative), and 2e-6..3e-5
        // for both at --step 1e-3, 4e-3, 8e-3.
        const double resolvable = std::abs(c["fd"].get<double>()) > 1e-2 * std::abs(j["components"][0]["fd"].get<double>()) ? 1e-6 : 3e-4;
        EXPECT_LE(c["rel_error"].get<double>(), resolvable) << c.dump();
    }
}

INSTANTIATE_TEST_SUITE_P(
    Beam61, GradientCheck,
    ::testing::Values(Point{"coprime_improved", "0.25,0.65"}, Point{"coprime_improved", "0.1,0.9"},
                      Point{"coprime_improved", "0.4,0.55"}, Point{"coprime_improved", "0.35,0.35"},
                      Point{"coprime_exact", "0.25,0.65"}, Point{"coprime_exact", "0.1,0.9"},
                      Point{"coprime_exact", "0.4,0.55"}, Point{"coprime_exact", "0.35,0.35"},
                      Point{"coprime_hiramoto", "0.25,0.65"}, Point{"coprime_hiramoto", "0.4,0.55"},
                      Point{"coprime_hiramoto", "0.35,0.35"}, Point{"coprime_hiramoto", "0.62,0.18"}));

TEST(GradientCheckCli, FailsBeyondTolerance) {
    // A tolerance below what any finite difference can reach makes the command fail with exit 4.
    const auto r = run_cli("check-gradient configs/thesis/beam_6_1.toml --tolerance 1e-16");
    EXPECT_EQ(r.exit_code, 4) << r.out;
}
