// End-to-end: [[constraints]] in run/validate, infeasible start points, --start-search, and
// `flexloc compare` on the constrained plates of Secs. 6.4-6.5.
#include "cli_runner.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>

namespace fs = std::filesystem;
using flexloc::e2e::run_cli;
using nlohmann::json;

namespace {

const std::string kPlate = "configs/thesis/plate_pzt_6_4.toml";
const std::string kTwoPatches = "configs/thesis/plate_2pzt_6_5.toml";

fs::path out_dir(const std::string& name) { return flexloc::e2e::fresh_dir("compare", name); }

std::string read(const fs::path& p) { return flexloc::e2e::read_text(p); }

// Issue 5's acceptance test for one comparison: every run ends ok, feasible (no overlap, no bad
// element: all constraints hold with branches chosen at the end point), with the patches' element
// counts unchanged and J within 1 % of the best run from the same start.
void expect_all_feasible_within_one_percent(const json& runs, size_t expected_runs) {
    ASSERT_TRUE(runs.is_array());
    ASSERT_EQ(runs.size(), expected_runs);
    for (const json& r : runs) {
        const std::string who = r["optimizer"].get<std::string>() + ": " + r.dump();
        ASSERT_EQ(r["status"], "ok") << who;
        for (const char* key : {"optimizer", "J", "x", "max_violation", "iterations", "f_evals", "g_evals", "wall_s", "stop_reason"})
            EXPECT_TRUE(r.contains(key)) << key;
        EXPECT_TRUE(r["feasible"].get<bool>()) << who;
        EXPECT_LE(r["max_violation"].get<double>(), 1e-8) << who;
        EXPECT_TRUE(r["element_counts_unchanged"].get<bool>()) << who;
        EXPECT_TRUE(r["closed_loop_stable"].get<bool>()) << who;
        EXPECT_LE(r["J_vs_best"].get<double>(), 0.01) << who;
        EXPECT_GT(r["f_evals"].get<int>(), 0) << who;
        EXPECT_GT(r["g_evals"].get<int>(), 0) << who;
    }
}

}  // namespace

TEST(Constraints, ValidateListsTheConstraintEntries) {
    const auto r = run_cli("validate " + kTwoPatches + " --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const json j = r.json();
    // 8 bound rows, 2 clearance rows per (patch, disturbance, direction), per direction one
    // spacing row and two offset-kept rows for the one pair of patches, 1 overlap row.
    EXPECT_EQ(j["constraints"].size(), 8u + 8u + 6u + 1u) << j["constraints"].dump();
    EXPECT_TRUE(j["start_violations"].empty());
}

TEST(Constraints, ConfigErrorsNameTheEntry) {
    auto r = run_cli("validate " + kPlate + " --set constraints[2].plugin=disturbance_clearence");
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("constraints[2].plugin"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("disturbance_clearance"), std::string::npos) << r.err;  // the available ones
    r = run_cli("validate " + kPlate + " --set constraints[2].p_z=3");
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("constraints[2].p_z"), std::string::npos) << r.err;
    r = run_cli("validate " + kPlate + " --set constraints[3].margin=0.1");
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("constraints[3]"), std::string::npos) << r.err;
}

TEST(Constraints, InfeasibleStartIsRefusedNamingEveryViolatedConstraint) {
    // Patch corner (1, 1): it ends at 1.24, so the disturbance at (1.2, 1.2) is 0.04 from its far
    // edges, closer than 2a/3 = 0.08: the corrected (3.34) row is violated by 0.04 in x and in y.
    for (const std::string& cmd : {"run " + kPlate + " --no-plots -q -o " + out_dir("infeasible").string(),
                                  "compare " + kPlate + " --optimizers mfd -q --no-plots -o " + out_dir("infeasible_cmp").string()}) {
        const auto r = run_cli(cmd + " --x 1.0,1.0");
        EXPECT_EQ(r.exit_code, 1) << cmd;
        EXPECT_NE(r.err.find("violates 2 constraints"), std::string::npos) << r.err;
        EXPECT_NE(r.err.find("g = 0.04"), std::string::npos) << r.err;
        EXPECT_NE(r.err.find("--start-search"), std::string::npos) << r.err;
    }
}

TEST(Constraints, StartSearchDrawsTheSameFeasibleStartForASeed) {
    // One mfd iteration is enough to see the start point in result.json (run refuses an
    // infeasible start, so a drawn start that got this far is feasible).
    std::vector<double> first;
    for (int repeat = 0; repeat < 2; ++repeat) {
        const fs::path dir = out_dir("search" + std::to_string(repeat));
        const auto r = run_cli("run " + kPlate + " --x 1.0,1.0 --start-search 20 --seed 4 --set optimizer.max_iterations=1 "
                               "--no-plots -q --json -o " + dir.string());
        ASSERT_EQ(r.exit_code, 0) << r.err;
        const auto x0 = r.json()["x0"].get<std::vector<double>>();
        ASSERT_EQ(x0.size(), 2u);
        EXPECT_FALSE(x0[0] == 1.0 && x0[1] == 1.0);
        if (repeat == 0) first = x0;
        else EXPECT_EQ(x0, first);  // deterministic for a seed
    }
    // No candidate can satisfy x1 <= -1: say so.
    const auto r = run_cli("run " + kPlate + " --start-search 5 --no-plots -q -o " + out_dir("search_none").string() +
                           " --set 'constraints[3]={plugin = \"linear\", A = [1.0, 0.0], b = [-1.0]}'");
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("--start-search 5: 0 of"), std::string::npos) << r.err;
}

TEST(Compare, RejectsABadOptimizerList) {
    auto r = run_cli("compare " + kPlate + " --optimizers mfd,ipopt:LD_SLSQP -q --no-plots -o " + out_dir("bad1").string());
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("no algorithm parameter"), std::string::npos) << r.err;
    r = run_cli("compare " + kPlate + " --optimizers mfd,nlopt:LD_SLSQPP -q --no-plots -o " + out_dir("bad2").string());
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("LD_SLSQPP"), std::string::npos) << r.err;
    r = run_cli("compare " + kPlate + " --optimizers mfd,simplex -q --no-plots -o " + out_dir("bad3").string());
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("simplex"), std::string::npos) << r.err;
}

TEST(Compare, Plate64EveryOptimizerEndsFeasibleWithinOnePercentOfTheBest) {
    const fs::path dir = out_dir("plate64");
    const auto r = run_cli("compare " + kPlate + " --optimizers mfd,ipopt,nlopt:LD_SLSQP,nlopt:LD_MMA --json -q -o " +
                           dir.string());
    ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
    const json summary = r.json();
    const json& runs = summary["runs"];
    expect_all_feasible_within_one_percent(runs, 4);
    // The files: compare.json is the printed object, compare.csv one row per run.
    EXPECT_EQ(json::parse(read(dir / "compare.json")), summary);
    const std::string csv = read(dir / "compare.csv");
    EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 5);
    EXPECT_EQ(csv.rfind("optimizer,start,x0_pair1.x,x0_pair1.y,pair1.x,pair1.y,J,", 0), 0u) << csv;
    EXPECT_TRUE(fs::exists(dir / "runs" / "nlopt_LD_SLSQP" / "1" / "history.csv"));
    // The plot of J against evaluations for every optimizer (PNG and SVG).
    for (const char* f : {"compare_J.png", "compare_J.svg"}) EXPECT_TRUE(fs::exists(dir / f)) << f;
    const std::string svg = read(dir / "compare_J.svg");
    for (const char* name : {"mfd", "ipopt", "nlopt:LD_SLSQP", "nlopt:LD_MMA"}) EXPECT_NE(svg.find(name), std::string::npos) << name;
}

TEST(Compare, Plate65EveryOptimizerEndsFeasibleWithinOnePercentOfTheBest) {
    // Two patches, all three conditional types (Sec. 6.5). From the config's start all four end
    // at the same corners, (0.01 L, 0.01 L) and (0.89 L, 0.89 L): J = 3.5911 (SLSQP, ipopt, MMA
    // agree to 1e-8 relative), mfd stops 0.03 % above it (its eps1 test on the LP's alpha*).
    const fs::path dir = out_dir("plate65");
    const auto r = run_cli("compare " + kTwoPatches + " --optimizers mfd,ipopt,nlopt:LD_SLSQP,nlopt:LD_MMA --json -q --no-plots -o " +
                           dir.string());
    ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
    expect_all_feasible_within_one_percent(r.json()["runs"], 4);
}

TEST(Compare, GradientDescentOnAConstrainedCaseIsReportedNotFaked) {
    // gradient_descent refuses trial steps that violate a constraint (no projection onto the
    // constraints): it stops where the first constraint blocks its steepest-descent path and says
    // so. compare reports that run as it is (feasible, not converged, J above the best).
    const auto r = run_cli("compare " + kTwoPatches + " --optimizers nlopt:LD_SLSQP,gradient_descent --json -q --no-plots -o " +
                           out_dir("plate65_gd").string());
    ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
    const json runs = r.json()["runs"];
    ASSERT_EQ(runs.size(), 2u);
    const json& gd = runs[1];
    EXPECT_EQ(gd["optimizer"], "gradient_descent");
    EXPECT_TRUE(gd["feasible"].get<bool>()) << gd.dump();
    EXPECT_FALSE(gd["converged"].get<bool>()) << gd.dump();
    EXPECT_GE(gd["J_vs_best"].get<double>(), 0.0);
    EXPECT_NE(gd["stop_reason"].get<std::string>().find("rejected"), std::string::npos) << gd.dump();
}

TEST(Constraints, RunLogSaysWhichBranchesTheOptimizerUses) {
    // Smooth optimizers keep the start point's branches and the log lists them; mfd re-chooses.
    auto r = run_cli("run " + kTwoPatches + " --set 'optimizer={plugin = \"ipopt\", max_iterations = 1}' --no-plots -o " +
                     out_dir("log_ipopt").string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    std::string log = r.out + r.err;
    EXPECT_NE(log.find("ipopt keeps the branches of the start point for the whole run"), std::string::npos) << log;
    EXPECT_NE(log.find("spacing(pair1, pair2, x): pair1 before pair2 in x"), std::string::npos) << log;
    EXPECT_NE(log.find("no overlap(pair1, pair2): separated in x (pair1 first)"), std::string::npos) << log;
    EXPECT_NE(log.find("conditional constraints kept the start point's branches"), std::string::npos) << log;
    r = run_cli("run " + kTwoPatches + " --set optimizer.max_iterations=1 --no-plots -o " + out_dir("log_mfd").string());
    ASSERT_EQ(r.exit_code, 0) << r.err;
    log = r.out + r.err;
    EXPECT_NE(log.find("mfd re-chooses the branches at every point"), std::string::npos) << log;
}

TEST(Compare, EveryOptimizerGetsTheSameFeasibleStartPoints) {
    // --starts 3 --start-search 40: the config's start, then the first two feasible draws; the
    // same three for both optimizers, and the same again for the same seed.
    std::vector<std::vector<double>> first;
    for (int repeat = 0; repeat < 2; ++repeat) {
        const auto r = run_cli("compare " + kPlate + " --optimizers nlopt:LD_SLSQP,ipopt --starts 3 --start-search 40 --seed 7 "
                               "--json -q -o " + out_dir("starts" + std::to_string(repeat)).string());
        ASSERT_EQ(r.exit_code, 0) << r.err;
        const json runs = r.json()["runs"];
        ASSERT_EQ(runs.size(), 6u);
        std::vector<std::vector<double>> x0;
        for (const json& run : runs) {
            x0.push_back(run["x0"].get<std::vector<double>>());
            EXPECT_TRUE(run["feasible"].get<bool>()) << run.dump();
        }
        EXPECT_EQ(x0[0], (std::vector<double>{0.6, 0.6}));  // the config's start comes first
        for (int k = 0; k < 3; ++k) EXPECT_EQ(x0[2 * k], x0[2 * k + 1]) << k;  // same start for both
        EXPECT_NE(x0[2], x0[0]);
        EXPECT_NE(x0[4], x0[2]);
        EXPECT_EQ(runs[2]["start"], 2);
        if (repeat == 0) first = x0;
        else EXPECT_EQ(x0, first);
    }
    // Without --start-search an infeasible draw is refused before any run, naming the start.
    const auto r = run_cli("compare " + kPlate + " --optimizers ipopt --starts 30 --seed 7 -q --no-plots -o " + out_dir("starts_bad").string());
    EXPECT_EQ(r.exit_code, 1);
    EXPECT_NE(r.err.find("the start point "), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("violates"), std::string::npos) << r.err;
}

TEST(Compare, Beam63SmoothOptimizersAgreeWithinOnePercent) {
    // Sec. 6.3 beam, J ~ 2e4: SLSQP stopped NLOPT_ROUNDOFF_LIMITED 10.7 % above ipopt before the
    // nlopt plugin scaled J by 1/|J(x0)| for it (scale_objective = "auto"). mfd (+12 %, its eps2
    // stop) and gradient_descent are not part of this claim (docs/performance.md).
    const auto r = run_cli("compare configs/thesis/beam_pzt_6_3_constrained.toml --optimizers ipopt,nlopt:LD_SLSQP,nlopt:LD_MMA --json -q -o " +
                           out_dir("beam63").string());
    ASSERT_EQ(r.exit_code, 0) << r.err << r.out;
    expect_all_feasible_within_one_percent(r.json()["runs"], 3);
}

TEST(Compare, ThreadsAndMpiRanksWriteWhatASerialCompareWrites) {
    // Four optimizers in-process on 1 thread, on 2 threads and on 2 MPI ranks: the same tables
    // and run directories, apart from the wall times (and the output directory in paths).
    const std::string args = "compare " + kPlate + " --optimizers mfd,ipopt,nlopt:LD_SLSQP,nlopt:LD_MMA -q --no-plots --seed 3 -o ";
    std::string error;
    const std::vector<fs::path> dirs = flexloc::e2e::run_serial_threaded_mpi(args, out_dir("parallel"), error);
    ASSERT_FALSE(dirs.empty()) << error;
    const fs::path& serial = dirs[0];
    const std::vector<fs::path> parallel(dirs.begin() + 1, dirs.end());
    const std::vector<std::string> varying = {"wall_s", "run_dir"};
    const json reference = flexloc::e2e::without_keys(json::parse(read(serial / "compare.json")), varying);
    ASSERT_EQ(reference["runs"].size(), 4u);
    for (const fs::path& dir : parallel) {
        SCOPED_TRACE(dir.string());
        EXPECT_EQ(flexloc::e2e::without_column(read(serial / "compare.csv"), "wall_s"),
                  flexloc::e2e::without_column(read(dir / "compare.csv"), "wall_s"));
        EXPECT_EQ(reference, flexloc::e2e::without_keys(json::parse(read(dir / "compare.json")), varying));
        for (const char* run : {"mfd", "ipopt", "nlopt_LD_SLSQP", "nlopt_LD_MMA"}) {
            const fs::path a = serial / "runs" / run / "1", b = dir / "runs" / run / "1";
            ASSERT_TRUE(fs::exists(a / "history.csv")) << a;
            EXPECT_EQ(read(a / "history.csv"), read(b / "history.csv")) << run;
            EXPECT_EQ(flexloc::e2e::without_keys(json::parse(read(a / "result.json")), varying),
                      flexloc::e2e::without_keys(json::parse(read(b / "result.json")), varying)) << run;
        }
    }
    if (parallel.size() == 1) GTEST_SKIP() << "flexloc built without MPI or mpirun missing: MPI part skipped";
}

TEST(Compare, SeedGoesOnlyToOptimizersThatDeclareOne) {
    // --seed reaches nlopt (its global algorithms draw random points); gradient_descent is
    // deterministic and has no seed key, so its run's resolved config has none.
    const fs::path dir = out_dir("seed_only_where_declared");
    const auto r = run_cli("compare configs/thesis/beam_6_1_4_case1.toml --optimizers gradient_descent,nlopt:LD_SLSQP "
                           "--seed 11 --json -q --no-plots -o '" + dir.string() + "'");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const std::string gd = read(dir / "runs" / "gradient_descent" / "1" / "config.toml");
    const std::string nlopt = read(dir / "runs" / "nlopt_LD_SLSQP" / "1" / "config.toml");
    EXPECT_EQ(gd.find("seed"), std::string::npos) << gd;
    EXPECT_NE(nlopt.find("seed = 11"), std::string::npos) << nlopt;
}

TEST(Compare, ASeedForADeterministicOptimizerIsAnUnknownKey) {
    for (const char* plugin : {"gradient_descent", "ipopt", "mfd"}) {
        const auto r = run_cli(std::string("validate configs/thesis/beam_6_1.toml --set optimizer.plugin=") + plugin +
                               " --set optimizer.seed=3");
        EXPECT_EQ(r.exit_code, 2) << plugin << ": " << r.err;
        EXPECT_NE(r.err.find("optimizer.seed"), std::string::npos) << r.err;
        EXPECT_NE(r.err.find("unknown key"), std::string::npos) << r.err;
    }
}
