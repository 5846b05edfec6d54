// Issue 15 item 3a: mfd on beam_pzt_6_3_constrained.toml from the config's start (0.15, 0.6) ends
// ~12 % above ipopt/nlopt (J = 23443.76 against 20871.10). Not its stop rule: the end point is a
// constrained local minimum of J. pair1 sits on its disturbance clearance (x1 = 0.35 - a - 2a/3 =
// 0.21667 m; J falls towards it), and along pair2.x J rises on both sides; to the left it keeps
// rising up to the remeshing step at pair2.x ~ 0.4985 m (a span of beam_fe's Sec. 5.2 mesh changes
// its element count there and J drops by ~47), beyond which lies the basin of ipopt's optimum
// (0.21667, 0.38333). mfd's steps stay in the start's basin; ipopt's first quasi-Newton steps jump
// over the ridge. Tightening every stop tolerance by 1e3-1e6 does not move it within the basin: the
// tight run either stops at the same point or, once its steps are down to the rounding of J
// (~1e-11 relative: the LAPACK and Eigen dense eigensolvers of beam_fe differ by that much, and
// decide whether a 1e-8 m step is a sufficient decrease), expands its line search across the
// ridge into ipopt's basin. mfd started on the other side of the ridge reaches ipopt's optimum.
#include "cli_runner.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

using flexloc::e2e::run_cli;
using nlohmann::json;

namespace {

const std::string kCase = "configs/thesis/beam_pzt_6_3_constrained.toml";

json run_case(const std::string& name, const std::string& args) {
    const auto dir = flexloc::e2e::fresh_dir("mfd_local_minimum", name);
    const auto r = run_cli("run " + kCase + " " + args + " --no-plots -q --json -o '" + dir.string() + "'");
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return r.exit_code == 0 ? r.json() : json::object();
}

double J_at(double x1, double x2) {
    char x[64];
    std::snprintf(x, sizeof x, "%.10g,%.10g", x1, x2);
    const auto r = run_cli("eval " + kCase + " --json --x " + x);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return r.exit_code == 0 ? r.json()["J"].get<double>() : NAN;
}

}  // namespace

TEST(MfdOnBeamPzt63Constrained, StopsAtAConstrainedLocalMinimumNotBecauseOfItsStopRule) {
    const json defaults = run_case("defaults", "--set 'optimizer={plugin = \"mfd\"}'");
    const json tight = run_case("tight", "--set 'optimizer={plugin = \"mfd\", eps1 = 1e-9, eps2 = 1e-14, eps3 = 1e-12}'");
    const json ipopt = run_case("ipopt", "--set 'optimizer={plugin = \"ipopt\"}'");
    ASSERT_TRUE(defaults.contains("J") && tight.contains("J") && ipopt.contains("J"));
    EXPECT_TRUE(defaults["feasible"].get<bool>());
    // measured 23443.7552 with both on main 1fa5a81 (Eigen's dense eigensolver); with the LAPACK one
    // the tight run ends at 20876.51 in ipopt's basin; ipopt's 20871.10 is 12.3 % lower than 23443.76
    const double J_tight = tight["J"].get<double>(), J_default = defaults["J"].get<double>();
    const bool same_point = std::abs(J_tight - J_default) <= 1e-6 * J_default;
    const bool other_basin = std::abs(J_tight - ipopt["J"].get<double>()) <= 1e-3 * ipopt["J"].get<double>();
    EXPECT_TRUE(same_point || other_basin) << "tight J = " << J_tight;
    EXPECT_GT(defaults["J"].get<double>(), 1.1 * ipopt["J"].get<double>());
    const double x1 = defaults["x"][0].get<double>(), x2 = defaults["x"][1].get<double>();
    EXPECT_NEAR(x1, 0.35 - 0.1 - 0.1 / 3, 1e-4);  // on the clearance of pair1 from the disturbance
    EXPECT_GT(x2, 0.5);
    EXPECT_LT(x2, 0.53);
    // A local minimum: J rises along pair2.x on both sides and when pair1 backs off its
    // constraint (1e-3 m steps; the rises are ~1 to ~30, far above J's rounding ~1e-6).
    const double J = defaults["J"].get<double>();
    EXPECT_GT(J_at(x1, x2 - 1e-3), J);
    EXPECT_GT(J_at(x1, x2 + 1e-3), J);
    EXPECT_GT(J_at(x1 - 1e-3, x2), J);
    // ... up to the remeshing step left of it, where J drops into the other basin.
    EXPECT_GT(J_at(x1, 0.499), J);
    EXPECT_LT(J_at(x1, 0.498), J_at(x1, 0.499) - 10.0);
}

TEST(MfdOnBeamPzt63Constrained, ReachesTheIpoptOptimumFromTheOtherSideOfTheRidge) {
    const json r = run_case("other_basin", "--set 'optimizer={plugin = \"mfd\"}' --x 0.15,0.45");
    const json ipopt = run_case("ipopt_other", "--set 'optimizer={plugin = \"ipopt\"}'");  // from the config's start
    ASSERT_TRUE(r.contains("J") && ipopt.contains("J"));
    EXPECT_TRUE(r["feasible"].get<bool>());
    // measured 20876.48 at (0.21659, 0.38338): eps_z's push-off keeps it 4e-5 m inside both
    // clearances (mfd README), so 0.1 % rather than ipopt's 1e-8
    EXPECT_NEAR(r["J"].get<double>(), ipopt["J"].get<double>(), 1e-3 * ipopt["J"].get<double>());
    EXPECT_NEAR(r["x"][1].get<double>(), 0.35 + 0.1 / 3, 1e-3);
}
