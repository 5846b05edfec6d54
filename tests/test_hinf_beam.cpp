// The H-infinity and MNRD plugins on the Sec. 6.1 beam through the CLI: Thm 4.1.7 (optimistic
// value <= gamma_min), the exact closed loop below gamma, low-authority next to exact, the
// gradients against finite differences (check-gradient) and the bad-input messages.
#include "cli_runner.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

using flexloc::e2e::run_cli;

namespace {

const std::vector<std::string> points = {"0.25,0.65", "0.35,0.35", "0.15,0.8", "0.45,0.6"};

nlohmann::json eval(const std::string& config, const std::string& x, const std::string& extra = "") {
    const auto r = run_cli("eval configs/thesis/" + config + " --x " + x + " --json " + extra);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return r.exit_code == 0 ? r.json() : nlohmann::json::object();
}

}  // namespace

TEST(HinfBeam, OptimisticValueBoundsGammaMinAndTheExactLoopIsBelowGamma) {
    for (const std::string& x : points) {
        const auto h = eval("beam_6_1_hinf.toml", x);
        const auto m = eval("beam_6_1_mnrd.toml", x);
        ASSERT_TRUE(h.contains("gamma_min") && m.contains("mnrd_hinf")) << x;
        const double gmin = h["gamma_min"], gamma = h["gamma"], norm = h["closed_loop_hinf"];
        EXPECT_TRUE(h["closed_loop_stable"].get<bool>()) << x;
        EXPECT_LT(h["stability_margin"].get<double>(), 0.0) << x;
        EXPECT_LT(norm, gamma) << x;           // the central controller meets its gamma
        EXPECT_GE(norm, gmin * (1 - 1e-6)) << x;  // and no controller beats gamma_min
        EXPECT_LE(m["mnrd_hinf"].get<double>(), gmin) << x;  // Thm 4.1.7
        EXPECT_GT(m["mnrd_h2sq"].get<double>(), 0.0) << x;
        std::cout << "x = " << x << ": gamma_min " << gmin << ", |T_c|_inf " << norm << ", mnrd_hinf " << m["mnrd_hinf"]
                  << ", J hinf " << h["J"] << ", J mnrd " << m["J"] << "\n";
    }
}

TEST(HinfBeam, LowAuthorityIsCloseToExact) {
    for (const std::string& x : points) {
        const auto l = eval("beam_6_1_lowauth.toml", x, "--tables");
        const auto h = eval("beam_6_1_hinf.toml", x);
        ASSERT_TRUE(l.contains("J") && h.contains("J")) << x;
        const double Jl = l["J"], Jh = h["J"];
        std::cout << "x = " << x << ": J lowauth " << Jl << " exact " << Jh << ", gamma_min lowauth " << l["gamma_min"]
                  << " exact " << h["gamma_min"] << "\n";
        // Low-authority approximation: the objectives agree to a few per cent on this lightly
        // damped beam (zeta = 0.001; the neglected off-diagonal ARE terms are O(zeta)).
        EXPECT_NEAR(Jl, Jh, 0.05 * Jh) << x;
        EXPECT_NEAR(l["gamma_min"].get<double>(), h["gamma_min"].get<double>(), 0.05 * h["gamma_min"].get<double>()) << x;
        // Table 6.5 style: diagonal X, Y next to the exact ones at the low-authority gamma, on the
        // physical modes (first 20 states), where the diagonal approximation is meant to hold.
        const auto& t = l["tables"];
        ASSERT_TRUE(t.contains("xinf_exact") && t.contains("xinf_diag")) << x;
        for (const char* which : {"xinf", "yinf"}) {
            double num = 0, den = 0;
            for (int i = 0; i < 20; ++i) {
                const double d = t[std::string(which) + "_diag"][i], e = t[std::string(which) + "_exact"][i];
                num += (d - e) * (d - e);
                den += e * e;
            }
            EXPECT_LT(std::sqrt(num / den), 0.05) << which << " at " << x;
        }
    }
}

TEST(HinfBeam, GradientsMatchFiniteDifferences) {
    for (const auto& [config, tol] : {std::pair{"beam_6_1_lowauth.toml", "1e-5"}, std::pair{"beam_6_1_hinf.toml", "1e-5"},
                                      std::pair{"beam_6_1_mnrd.toml", "1e-4"}}) {
        for (const std::string& x : {std::string("0.25,0.65"), std::string("0.35,0.35")}) {
            const auto r = run_cli(std::string("check-gradient configs/thesis/") + config + " --x " + x + " --tolerance " + tol + " --json");
            EXPECT_EQ(r.exit_code, 0) << config << " at " << x << ": " << r.out << r.err;
            if (r.exit_code == 0) std::cout << config << " at " << x << ": max rel error " << r.json()["max_rel_error"] << "\n";
        }
    }
}

TEST(HinfBeam, BadInputNamesTheCondition) {
    for (const char* config : {"beam_6_1_lowauth.toml", "beam_6_1_hinf.toml"}) {
        const auto c = run_cli(std::string("eval configs/thesis/") + config + " --set weights.control=0");
        EXPECT_NE(c.exit_code, 0);
        EXPECT_NE(c.err.find("D12_rank_deficient"), std::string::npos) << c.err;
        const auto n = run_cli(std::string("eval configs/thesis/") + config + " --set weights.sensor_noise=0");
        EXPECT_NE(n.exit_code, 0);
        EXPECT_NE(n.err.find("D21_rank_deficient"), std::string::npos) << n.err;
        const auto g = run_cli(std::string("eval configs/thesis/") + config + " --set controller.gamma_max=1e-3");
        EXPECT_NE(g.exit_code, 0);
        EXPECT_NE(g.err.find("gamma_infeasible"), std::string::npos) << g.err;
    }
}
