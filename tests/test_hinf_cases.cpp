// The H-infinity and MNRD plugins at Table 6.2's sensor-noise weight 1e-5 through the CLI: the
// Sec. 6.1 beam and the Sec. 6.4 PZT plate (Thm 4.1.7, exact closed loop stable and below gamma,
// low-authority next to exact, MNRD below both), check-gradient on plate_fe and beam_fe, and the
// bad-input messages of the H-infinity design.
#include "cli_runner.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <string>
#include <vector>

using flexloc::e2e::run_cli;

namespace {

nlohmann::json eval(const std::string& config, const std::string& x, const std::string& extra = "") {
    const auto r = run_cli("eval " + config + " --x " + x + " --json " + extra);
    EXPECT_EQ(r.exit_code, 0) << config << " at " << x << ": " << r.err;
    return r.exit_code == 0 ? r.json() : nlohmann::json::object();
}

// The exact design at x: stable, ||T_zw||_inf in [gamma_min, gamma), and the MNRD optimistic value
// at most gamma_min (Thm 4.1.7).
void check_exact_design(const std::string& hinf_config, const std::string& mnrd_config, const std::string& x) {
    const auto h = eval(hinf_config, x);
    const auto m = eval(mnrd_config, x);
    ASSERT_TRUE(h.contains("gamma_min") && h.contains("closed_loop_hinf") && m.contains("mnrd_hinf")) << x;
    const double gmin = h["gamma_min"], gamma = h["gamma"], norm = h["closed_loop_hinf"];
    EXPECT_TRUE(h["closed_loop_stable"].get<bool>()) << x;
    EXPECT_LT(h["stability_margin"].get<double>(), 0.0) << x;
    EXPECT_LT(norm, gamma) << x;
    EXPECT_GE(norm, gmin * (1 - 1e-6)) << x;
    EXPECT_LE(m["mnrd_hinf"].get<double>(), gmin * (1 + 1e-6)) << x;
    for (const auto& w : h["warnings"]) ADD_FAILURE() << "warning at " << x << ": " << w;
    std::cout << hinf_config << " x = " << x << ": gamma_min " << gmin << ", |T_c|_inf " << norm << ", mnrd_hinf "
              << m["mnrd_hinf"] << ", J hinf " << h["J"] << ", J mnrd " << m["J"] << "\n";
}

// beam_6_1_fem.toml with another controller (its [controller] section replaced).
std::string fem_variant(const std::string& plugin) {
    std::ifstream in(std::string(FLEXLOC_SOURCE_DIR) + "/configs/thesis/beam_6_1_fem.toml");
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const std::string from = "plugin = \"coprime_improved\"\nalpha = 100.0\nbeta = 1.02\n";
    const size_t at = text.find(from);
    EXPECT_NE(at, std::string::npos);
    if (at != std::string::npos) text.replace(at, from.size(), "plugin = \"" + plugin + "\"\n");
    const std::string path = std::string(FLEXLOC_BINARY_DIR) + "/tests/beam_6_1_fem_" + plugin + ".toml";
    std::ofstream(path) << text;
    return path;
}

void check_gradient(const std::string& config, const std::string& x, double tolerance) {
    const auto r = run_cli("check-gradient " + config + (x.empty() ? "" : " --x " + x) + " --tolerance " +
                           std::to_string(tolerance) + " --json");
    EXPECT_EQ(r.exit_code, 0) << config << " " << x << ": " << r.out << r.err;
}

}  // namespace

TEST(HinfCases, BeamAtTableNoiseExactLoopBelowGammaAndOptimisticBound) {
    for (const std::string x : {"0.25,0.65", "0.15,0.8", "0.45,0.6"})
        check_exact_design("configs/thesis/beam_6_1_hinf.toml", "configs/thesis/beam_6_1_mnrd.toml", x);
}

TEST(HinfCases, PlateExactLoopBelowGammaAndOptimisticBound) {
    for (const std::string x : {"0.6,0.6", "1.0,0.4", "1.6,0.8"})
        check_exact_design("configs/thesis/plate_pzt_6_4_hinf.toml", "configs/thesis/plate_pzt_6_4_mnrd.toml", x);
}

TEST(HinfCases, PlateLowAuthorityCloseToExactAndMnrdBelowBoth) {
    // Figs. 6.39-6.43: the low-authority design tracks the exact one; the optimistic (MNRD) H2^2 is
    // below every designed controller's J.
    for (const std::string x : {"0.6,0.6", "1.0,0.4"}) {
        const auto l = eval("configs/thesis/plate_pzt_6_4_lowauth.toml", x, "--tables");
        const auto h = eval("configs/thesis/plate_pzt_6_4_hinf.toml", x);
        const auto m = eval("configs/thesis/plate_pzt_6_4_mnrd.toml", x);
        ASSERT_TRUE(l.contains("J") && h.contains("J") && m.contains("J")) << x;
        const double Jl = l["J"], Jh = h["J"], Jm = m["J"];
        EXPECT_NEAR(l["gamma_min"].get<double>(), h["gamma_min"].get<double>(), 2e-3 * h["gamma_min"].get<double>()) << x;
        EXPECT_GT(Jl, Jh) << x;
        EXPECT_LT(Jl, 1.1 * Jh) << x;
        EXPECT_LT(Jm, Jh) << x;
        EXPECT_EQ(l["tables"]["hinf_are_solutions"]["columns"],
                  nlohmann::json::array({"X_inf (4.23) exact", "X_inf (4.23) diagonal", "Y_inf (4.24) exact",
                                         "Y_inf (4.24) diagonal"}))
            << x;
    }
}

TEST(HinfCases, CheckGradientOnPlateFe) {
    check_gradient("configs/thesis/plate_pzt_6_4_lowauth.toml", "", 1e-5);
    check_gradient("configs/thesis/plate_pzt_6_4_hinf.toml", "", 1e-5);
    check_gradient("configs/thesis/plate_pzt_6_4_hinf.toml", "1.0,0.4", 1e-5);
    check_gradient("configs/thesis/plate_pzt_6_4_mnrd.toml", "", 1e-4);
}

TEST(HinfCases, CheckGradientOnBeamFe) {
    check_gradient(fem_variant("mnrd"), "", 1e-4);
    // Table 6.2's sensor noise 1e-5: 8.6e-8 measured (2.7e-4 before control::h2_squared refined
    // its badly conditioned Gramians, ||A_c|| / |max Re lambda| ~ 1e14), and 3e-7 at noise 1e-3.
    check_gradient(fem_variant("low_authority_hinf"), "", 1e-5);
    check_gradient(fem_variant("low_authority_hinf") + " --set weights.sensor_noise=1e-3", "", 1e-5);
}

TEST(HinfCases, CheckGradientOnBeamModalLowAuthority) {
    // Noise 1e-5: 2e-8 measured (7e-5 before the Gramian refinement); 1e-3: 3e-8.
    check_gradient("configs/thesis/beam_6_1_lowauth.toml", "", 1e-5);
    check_gradient("configs/thesis/beam_6_1_lowauth.toml --set weights.sensor_noise=1e-3", "", 1e-5);
}

TEST(HinfCases, CheckGradientOnBeamExactAtTableNoise) {
    // hinf_exact on the Sec. 6.1 beam at Table 6.2's sensor noise 1e-5. Measured: 8.7e-8 at the
    // start, 3.0e-7 at (0.15, 0.8), 5.1e-7 at (0.35, 0.35), 4.0e-7 on beam_fe; it was 2.6e-3 with
    // SB02OD's filter ARE solution (residual up to 3e-6, ~1e-6 noise in J) and the closed loop in
    // (x, x_K) coordinates (1e-6 absolute roundoff from the cancelling observer gains, ~1e-3 in
    // the gradient). Noise 1e-3 stays covered on beam_fe.
    check_gradient("configs/thesis/beam_6_1_hinf.toml", "", 1e-5);
    check_gradient("configs/thesis/beam_6_1_hinf.toml", "0.15,0.8", 1e-5);
    check_gradient("configs/thesis/beam_6_1_hinf.toml", "0.35,0.35", 1e-5);
    check_gradient(fem_variant("hinf_exact"), "", 1e-5);
    check_gradient(fem_variant("hinf_exact") + " --set weights.sensor_noise=1e-3", "", 1e-5);
}

TEST(HinfCases, BeamExactDesignIsTheStabilizingFilterSolution) {
    // At (0.15, 0.8) SB02OD's filter ARE solution (block-diagonal realization) had its slow pole
    // at -6.6e-6 and J = 24.5390; Newton in long double moves it to the stabilizing solution's
    // -7.513e-5 and J = 24.52925, the values a long-double eigensolver and Kronecker H2 give in
    // both the block-diagonal and the original realization (measured, hinf_exact/README.md).
    const auto h = eval("configs/thesis/beam_6_1_hinf.toml", "0.15,0.8");
    ASSERT_TRUE(h.contains("J"));
    // The reported margin is a double-precision eigenvalue of a closed loop with ||A_c|| ~ 1e9:
    // -7.57e-5 measured; the bound separates it from the old -6.6e-6 by a wide gap.
    EXPECT_NEAR(h["stability_margin"].get<double>(), -7.513e-5, 0.3e-5);
    EXPECT_NEAR(h["J"].get<double>(), 24.52925, 1e-5);
}

TEST(HinfCases, BeamExactJIsSmoothAtTableNoise) {
    // hinf_exact on the Sec. 6.1 beam at sensor noise 1e-5: J jumped by up to 4 % between points
    // 1e-4 apart, because the double Bartels-Stewart H2 solve of the closed loop
    // (||A_c||_F ~ 5e9 from the filter gains, slow pole ~ -5e-5) had percent-level forward error.
    // With the Gramian refinement in control::h2_squared J agrees with a long-double
    // Kronecker solve of the same closed loop to 3e-10 (measured at (0.25, 0.65)), and
    // neighbouring J differ by the slope, |dJ/dx1| ~ 9.3, i.e. about 4.5e-5 J per 1e-4 step. Bound
    // 1e-4 J per step: a quarter of the old jumps would break it, the slope does not.
    std::vector<double> J;
    for (const std::string x : {"0.25", "0.2501", "0.2502", "0.2503", "0.2504"}) {
        const auto h = eval("configs/thesis/beam_6_1_hinf.toml", x + ",0.65");
        ASSERT_TRUE(h.contains("J")) << x;
        J.push_back(h["J"].get<double>());
    }
    for (size_t k = 1; k < J.size(); ++k) {
        EXPECT_LT(std::abs(J[k] - J[k - 1]), 1e-4 * J[0]) << "step " << k;
        EXPECT_LT(J[k], J[k - 1]) << "J decreases along x1 here (dJ/dx1 ~ -9.3), step " << k;
    }
}

TEST(HinfCases, BeamGammaMinWhereTheFilterAreUsedToFailSpuriously) {
    // `flexloc run beam_6_1_hinf.toml` used to stop at (0.32661, 0.59988) with gamma_min = 267.4:
    // the filter ARE failed (SB02OD INFO = 5, or its slow pole inside the roundoff margin) at
    // gamma = 4, 16, 64, 256, while a design at 1.01 * 2.67 has ||T_zw||_inf = 2.697. Then, with
    // the first SB02OD retry only, the run stopped near (0.497, 0.495) with gamma_min = 1013
    // (both SB02OD attempts INFO = 4 at every gamma). Now: the full-information bound (first or
    // second resonance) is gamma_min, and the exact design sits between gamma_min and gamma.
    for (const std::string x : {"0.32660675276311807,0.5998777780372873", "0.3266,0.5999", "0.4965459976511513,0.4950413986407162",
                                "0.5007054485223572,0.49575107901999965"})
        check_exact_design("configs/thesis/beam_6_1_hinf.toml", "configs/thesis/beam_6_1_mnrd.toml", x);
}

TEST(HinfCases, BeamGammaMinHasNoJumpAlongTheFormerlyFailingPath) {
    // The old run's last step, (0.325622, 0.587667) -> (0.326607, 0.599878), and half of it
    // beyond: gamma_min measured 2.65616 .. 2.67953, 0.13-0.16 % per point, X-ARE active at the
    // first resonance (w = 9.866) throughout; the old jump was a factor of 100.
    std::vector<double> g;
    for (int k = 0; k <= 6; ++k) {
        const double t = 0.25 * k;
        const std::string x = std::to_string(0.325622 + t * (0.326607 - 0.325622)) + "," + std::to_string(0.587667 + t * (0.599878 - 0.587667));
        const auto h = eval("configs/thesis/beam_6_1_hinf.toml", x);
        ASSERT_TRUE(h.contains("gamma_min")) << x;
        g.push_back(h["gamma_min"].get<double>());
        EXPECT_NEAR(h["gamma_min_frequency"].get<double>(), 9.866, 1e-3) << x;
        for (const auto& w : h["warnings"]) ADD_FAILURE() << "warning at " << x << ": " << w;
    }
    for (size_t k = 1; k < g.size(); ++k) {
        EXPECT_GT(g[k], g[k - 1]) << "step " << k;
        EXPECT_LT(g[k] / g[k - 1] - 1.0, 3e-3) << "step " << k;
    }
}

TEST(HinfCases, BeamRunAtTableNoiseConverges) {
    // Gradient descent with hinf_exact at sensor noise 1e-5 (about 13 s): measured 17 iterations
    // to x* = (0.50136, 0.49758), J* = 8.634355, gamma_min 2.70918 (X-ARE, second resonance),
    // ||T_zw||_inf 2.70926 < gamma 2.73627, stop on the step tolerance (hinf_exact/README.md).
    const std::string dir = std::string(FLEXLOC_BINARY_DIR) + "/tests/runs/beam_6_1_hinf";
    const auto r = run_cli("run configs/thesis/beam_6_1_hinf.toml -o " + dir + " --json --no-plots");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = r.json();
    EXPECT_TRUE(j["converged"].get<bool>()) << j["stop_reason"];
    EXPECT_EQ(j["stop_reason"].get<std::string>().find("admissible region"), std::string::npos) << j["stop_reason"];
    EXPECT_LE(j["iterations"].get<int>(), 30);
    EXPECT_NEAR(j["J"].get<double>(), 8.634355, 1e-3);
    const std::vector<double> x = j["x"].get<std::vector<double>>();
    EXPECT_NEAR(x[0], 0.50136, 2e-3);
    EXPECT_NEAR(x[1], 0.49758, 2e-3);
    EXPECT_NEAR(j["gamma_min"].get<double>(), 2.70918, 1e-3);
    EXPECT_LT(j["closed_loop_hinf"].get<double>(), j["gamma"].get<double>());
    EXPECT_GE(j["closed_loop_hinf"].get<double>(), j["gamma_min"].get<double>() * (1 - 1e-6));
}

TEST(HinfCases, GammaMinOnTheThesisCasesTakesTwoRiccatiVerdicts) {
    // Issue 13: where the X-ARE's frequency-domain bound is gamma_min (every thesis case tried),
    // the verdict just above it and the check below it are all the Riccati solves gamma_min needs
    // (7 verdicts and 3 peak searches before; hinf_exact/README.md).
    for (const auto& [config, x] : {std::pair{"configs/thesis/beam_6_1_hinf.toml", "0.25,0.65"}, {"configs/thesis/beam_6_1_hinf.toml", "0.15,0.8"},
                                    {"configs/thesis/plate_pzt_6_4_hinf.toml", "0.6,0.6"}}) {
        const auto h = eval(config, x);
        ASSERT_TRUE(h.contains("gamma_min_verdicts")) << config << " " << x;
        EXPECT_EQ(h["gamma_min_verdicts"].get<double>(), 2.0) << config << " " << x;
        EXPECT_TRUE(h.contains("gamma_min_frequency")) << "the X-ARE bound is gamma_min at " << x;
    }
}

TEST(HinfCases, BeamWithManyModesIsSolvedAfterBoundedWork) {
    // Issue 14 item 6: 90 modes ran 300 s with no output, 40 modes 62 s and then failed: SB02OD
    // could not solve the filter ARE (sensor noise 1e-5) from its bound up to ~1e4 (INFO = 5, then
    // the long-double Hamiltonian's residual above 1e-10), and from session 11 four successive
    // unexplained failures ended the search in a named error (gamma_min_unresolved; that rule is
    // still tested on a synthetic plant in hinf_common_test). Since session 12 the filter ARE
    // comes from the diagonally balanced Hamiltonian (verdicts) and Newton from it (the design),
    // which solve it: gamma_min is the X-ARE's bound after the two verdicts of the 10-mode case,
    // and J is the closed-loop H2^2 of scripts/hinf-exact-reference-j.py (X, Y and the Gramian
    // by Newton with 30-digit residuals on the exported plant at the same gamma): 21.287168292768,
    // the code's 1.35e-10 relative above it (docs/performance.md, "Issue 13, session 12"); the
    // bound is 7x that. Not timed: the verdict count is asserted.
    const auto r = run_cli("eval configs/thesis/beam_6_1_hinf.toml --set structure.modes=40 --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = r.json();
    EXPECT_EQ(j["gamma_min_verdicts"].get<double>(), 2.0);
    EXPECT_TRUE(j["closed_loop_stable"].get<bool>());
    // The central controller meets the bound it was designed for (AB13DD, independent of the AREs).
    EXPECT_LT(j["closed_loop_hinf"].get<double>(), j["gamma"].get<double>());
    EXPECT_GE(j["closed_loop_hinf"].get<double>(), j["gamma_min"].get<double>() * (1 - 1e-6));
    EXPECT_NEAR(j["J"].get<double>(), 21.287168292768, 2e-8);
}

TEST(HinfCases, EvalReportsTheDesignAndTablesShowDiagonalNextToExact) {
    const auto r = run_cli("eval configs/thesis/plate_pzt_6_4_lowauth.toml --tables");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    for (const char* part : {"closed_loop_hinf", "gamma_min", "gamma ", "H-infinity ARE solutions", "X_inf",
                             "(closed-loop H-infinity norm of w -> z)"})
        EXPECT_NE(r.out.find(part), std::string::npos) << part << " missing in:\n" << r.out;
    // The scalars share one column: each value starts where the longest key's value does.
    const std::size_t solves = r.out.find("\ngamma_min_verdicts "), gamma = r.out.find("\ngamma ");
    ASSERT_NE(solves, std::string::npos) << r.out;
    ASSERT_NE(gamma, std::string::npos) << r.out;
    const auto value_column = [&](std::size_t line) { return r.out.find_first_not_of(' ', r.out.find(' ', line + 1)) - line; };
    EXPECT_EQ(value_column(solves), value_column(gamma)) << r.out;
}

TEST(HinfCases, BadInputNamesTheFailedCondition) {
    struct Case {
        const char* set;
        int code;
        const char* condition;
        const char* hint;
    };
    for (const char* config : {"configs/thesis/beam_6_1_hinf.toml", "configs/thesis/beam_6_1_lowauth.toml"})
        for (const Case& c : {Case{"weights.control=0", 3, "[D12_rank_deficient]", "control weight"},
                              Case{"weights.sensor_noise=0", 3, "[D21_rank_deficient]", "sensor-noise weight"},
                              Case{"controller.gamma_max=1e-3", 3, "[gamma_infeasible]", "gamma_max"}}) {
            const auto r = run_cli(std::string("eval ") + config + " --set " + c.set);
            EXPECT_EQ(r.exit_code, c.code) << config << " " << c.set << ": " << r.err;
            EXPECT_NE(r.err.find(c.condition), std::string::npos) << r.err;
            EXPECT_NE(r.err.find(c.hint), std::string::npos) << r.err;
            EXPECT_EQ(r.err.find("terminate"), std::string::npos) << r.err;
        }
}
