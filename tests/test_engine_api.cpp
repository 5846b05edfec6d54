// The engine library API (flexloc/engine/*.hpp) on the Sec. 6.1 beam with the built plugins:
// optimize() with its callbacks, its errors, runs on threads, the writers and the provenance.
#include "cli_runner.hpp"

#include "engine/process.hpp"
#include "flexloc/engine/config.hpp"
#include "flexloc/engine/pipeline.hpp"
#include "flexloc/engine/plugin_host.hpp"
#include "flexloc/engine/provenance.hpp"
#include "flexloc/engine/run.hpp"

#include "flexloc/errors.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <sstream>
#include <thread>

namespace fs = std::filesystem;
using namespace flexloc;
using nlohmann::json;

namespace {

const std::string kBeam = std::string(FLEXLOC_SOURCE_DIR) + "/configs/thesis/beam_6_1.toml";

const engine::PluginHost& host() {
    engine::tune_process();  // as the CLI does (one OpenBLAS thread), so that results compare exactly
    static const engine::PluginHost h({std::string(FLEXLOC_BINARY_DIR) + "/lib/flexloc/plugins"});
    return h;
}

// The beam with a short gradient-descent run, so that every test stays fast.
engine::Case beam_case(int max_iterations = 8) {
    engine::Config config = engine::Config::load(kBeam);
    config.apply_override("optimizer.max_iterations=" + std::to_string(max_iterations));
    return engine::load_case(config, host(), true);
}

engine::RunResult run(const engine::Case& c, const engine::OptimizeOptions& options = {}) {
    const auto optimizer = engine::create_optimizer(c, host());
    return engine::optimize(c, *optimizer, options);
}

void expect_same_run(const engine::RunResult& a, const engine::RunResult& b) {
    EXPECT_EQ(a.optimization.x, b.optimization.x);
    EXPECT_EQ(a.optimization.J, b.optimization.J);
    EXPECT_EQ(a.optimization.iterations, b.optimization.iterations);
    EXPECT_EQ(a.optimization.f_evals, b.optimization.f_evals);
    EXPECT_EQ(a.optimization.stop_reason, b.optimization.stop_reason);
    ASSERT_EQ(a.history.size(), b.history.size());
    for (std::size_t i = 0; i < a.history.size(); ++i) EXPECT_EQ(engine::history_row(a.history[i]), engine::history_row(b.history[i]));
}

}  // namespace

TEST(EngineApi, OptimizeReportsTheStartAndEveryIterateThroughItsCallbacks) {
    const engine::Case c = beam_case();
    int starts = 0;
    double J0 = 0.0;
    std::vector<IterationRecord> seen;
    engine::OptimizeOptions options;
    options.on_start = [&](double J) {
        ++starts;
        J0 = J;
        EXPECT_TRUE(seen.empty());  // before the first iteration
    };
    options.on_iteration = [&](const IterationRecord& r) { seen.push_back(r); };
    const engine::RunResult r = run(c, options);
    EXPECT_EQ(starts, 1);
    EXPECT_EQ(r.x0, c.x0);  // empty options.x0: the case's start
    EvaluationRequest value_only;
    value_only.gradient = false;
    EXPECT_EQ(J0, engine::evaluate(c, c.x0, value_only).evaluation.J);
    EXPECT_EQ(r.J0, J0);
    ASSERT_FALSE(seen.empty());
    ASSERT_EQ(seen.size(), r.history.size());
    for (std::size_t i = 0; i < seen.size(); ++i) EXPECT_EQ(seen[i].x, r.history[i].x);
    EXPECT_LT(r.optimization.J, r.J0);  // gradient descent went downhill
    // The final evaluation is J at the optimizer's end point, with the report scalars.
    EXPECT_DOUBLE_EQ(r.final_evaluation.J, r.optimization.J);
    EXPECT_EQ(r.final_evaluation.gradient.size(), 2);
    EXPECT_TRUE(r.final_evaluation.closed_loop_stable);
    EXPECT_GT(r.optimization.wall_s, 0.0);
    EXPECT_TRUE(r.feasible);  // no constraints: only the bounds
    EXPECT_EQ(r.max_violation, 0.0);
}

TEST(EngineApi, OptimizeStartsWhereItIsToldAndRefusesPointsOutsideTheBounds) {
    const engine::Case c = beam_case(2);
    engine::OptimizeOptions options;
    options.x0 = Vec::Constant(2, 0.5);
    EXPECT_EQ(run(c, options).x0, options.x0);
    options.x0 = Vec::Constant(2, 1.5);  // beyond the beam's length
    EXPECT_THROW(run(c, options), Error);
    options.x0 = Vec::Constant(3, 0.5);
    EXPECT_THROW(run(c, options), Error);
    // A case loaded without an optimizer has none to create.
    std::string text = e2e::read_text(kBeam);
    text = text.substr(0, text.find("[optimizer]"));
    const engine::Config config = engine::Config::parse(text, "beam without optimizer");
    EXPECT_THROW(engine::create_optimizer(engine::load_case(config, host(), false), host()), Error);
}

TEST(EngineApi, CallbackExceptionsPropagate) {
    const engine::Case c = beam_case();
    engine::OptimizeOptions options;
    options.on_iteration = [](const IterationRecord& r) {
        if (r.iteration >= 2) throw std::runtime_error("stop here");
    };
    EXPECT_THROW(run(c, options), std::runtime_error);
}

TEST(EngineApi, RunsOnThreadsWithTheirOwnCasesEqualTheSerialRuns) {
    std::vector<Vec> starts = {Vec::Constant(2, 0.2), Vec::Constant(2, 0.6)};
    starts[1][1] = 0.8;
    std::vector<engine::RunResult> serial, threaded(starts.size());
    for (const Vec& x0 : starts) {
        engine::OptimizeOptions options;
        options.x0 = x0;
        serial.push_back(run(beam_case(), options));
    }
    std::vector<std::thread> threads;
    for (std::size_t k = 0; k < starts.size(); ++k)
        threads.emplace_back([&, k] {
            const engine::Case c = beam_case();
            engine::OptimizeOptions options;
            options.x0 = starts[k];
            threaded[k] = run(c, options);
        });
    for (std::thread& t : threads) t.join();
    for (std::size_t k = 0; k < starts.size(); ++k) expect_same_run(serial[k], threaded[k]);
    EXPECT_NE(serial[0].optimization.x, serial[1].optimization.x);  // the two runs differ at all
}

TEST(EngineApi, WritersAndTheCliRunAgree) {
    const engine::Case c = beam_case();
    const engine::RunResult r = run(c);
    // history rows carry 17 significant digits: the iterate reads back exactly.
    EXPECT_EQ(engine::history_header(c), "iteration," + c.variables[0] + "," + c.variables[1] + ",J,gradient_norm,step,f_evals,g_evals");
    std::stringstream row(engine::history_row(r.history.back()));
    std::string cell;
    std::getline(row, cell, ',');
    EXPECT_EQ(std::stoi(cell), r.history.back().iteration);
    for (int i = 0; i < 2; ++i) {
        std::getline(row, cell, ',');
        EXPECT_EQ(std::stod(cell), r.history.back().x[i]);
    }
    const json j = engine::result_json(c, r);
    EXPECT_EQ(j["J"].get<double>(), r.optimization.J);
    EXPECT_EQ(j["x"].get<std::vector<double>>(), std::vector<double>(r.optimization.x.data(), r.optimization.x.data() + 2));
    EXPECT_EQ(j["iterations"].get<int>(), r.optimization.iterations);
    EXPECT_EQ(j["optimizer"], "gradient_descent");
    // `flexloc run` is this call: same J, same history file.
    const fs::path dir = e2e::fresh_dir("engine_api", "cli_run");
    const auto cli = e2e::run_cli("run configs/thesis/beam_6_1.toml --set optimizer.max_iterations=8 --json --no-plots -o " + dir.string());
    ASSERT_EQ(cli.exit_code, 0) << cli.err;
    EXPECT_EQ(cli.json()["J"].get<double>(), r.optimization.J);
    std::string expected = engine::history_header(c) + "\n";
    for (const IterationRecord& rec : r.history) expected += engine::history_row(rec) + "\n";
    EXPECT_EQ(e2e::read_text(dir / "history.csv"), expected);
}

TEST(EngineApi, ProvenanceNamesTheBuildThePluginLibrariesAndEveryDefault) {
    const engine::Case c = beam_case();
    json p = engine::provenance_json(c, host(), 42);
    const engine::BuildInfo& b = engine::build_info();
    EXPECT_EQ(p["version"], b.version);
    EXPECT_EQ(p["commit"], b.commit);
    EXPECT_EQ(p["abi_tag"], engine::host_abi_tag());
    EXPECT_EQ(p["compiler"], b.compiler);
    EXPECT_EQ(p["seed"], 42);
    ASSERT_EQ(p["plugins"].size(), 4u);  // structure, weighting, controller, optimizer (no constraints)
    const std::vector<std::pair<std::string, std::string>> expected = {{"structure", "beam_modal"},
                                                                       {"weighting", "transfer_function"},
                                                                       {"controller", "coprime_improved"},
                                                                       {"optimizer", "gradient_descent"}};
    for (std::size_t i = 0; i < expected.size(); ++i) {
        const json& plugin = p["plugins"][i];
        EXPECT_EQ(plugin["kind"], expected[i].first);
        EXPECT_EQ(plugin["name"], expected[i].second);
        const fs::path library = plugin["library"].get<std::string>();
        EXPECT_TRUE(library.is_absolute()) << library;
        EXPECT_TRUE(fs::exists(library)) << library;
    }
    // Every declared parameter is in the resolved config, given or defaulted.
    json config = p["config"];
    for (const auto& [section, kind] : {std::pair{"structure", PluginKind::structure}, std::pair{"weights", PluginKind::weighting},
                                        std::pair{"controller", PluginKind::controller},
                                        std::pair{"optimizer", PluginKind::optimizer}}) {
        const PluginDescriptor& d = host().find(config[section]["plugin"].get<std::string>(), kind);
        for (const ParameterSpec& s : d.info.parameters)
            EXPECT_TRUE(config[section].contains(s.name)) << section << "." << s.name;
    }
    EXPECT_EQ(config["optimizer"]["max_iterations"], 8);                 // the override
    EXPECT_EQ(config["actuator"].size(), 2u);
    EXPECT_EQ(config["actuator"][1]["position"], 0.65);                  // given in the file
    EXPECT_EQ(config["disturbance"][0]["weight"]["den"], json({0.03, 1.0}));
    EXPECT_EQ(config["weights"]["control"]["num"], json({0.4}));
}

TEST(EngineApi, VersionPrintsVersionCommitAbiTagAndCompiler) {
    const auto r = e2e::run_cli("--version");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const engine::BuildInfo& b = engine::build_info();
    EXPECT_EQ(r.out, "flexloc " + b.version + "\ncommit   " + b.commit + "\nABI tag  " + b.abi_tag + "\ncompiler " + b.compiler + "\n");
    // The commit is a full hash (maybe "-dirty") of the tree this was built from, or "unknown".
    const std::string hash = b.commit.substr(0, b.commit.find('-'));
    if (b.commit != "unknown") {
        EXPECT_EQ(hash.size(), 40u) << b.commit;
        EXPECT_EQ(hash.find_first_not_of("0123456789abcdef"), std::string::npos) << b.commit;
    }
}

// One name per design variable everywhere (issue 16): --set pair1.x=... sets the start like
// --x and --grid pair1.x do, and equals setting the config key the structure reads it from.
TEST(EngineApi, SetOfADesignVariableSetsItsStart) {
    engine::Config by_name = engine::Config::load(kBeam);
    by_name.apply_override("pair1.x=0.3");
    engine::Config by_key = engine::Config::load(kBeam);
    by_key.apply_override("actuator[1].position=0.3");
    const engine::Case a = engine::load_case(by_name, host(), false);
    const engine::Case b = engine::load_case(by_key, host(), false);
    EXPECT_EQ(a.x0, b.x0);
    EXPECT_EQ(a.x0[0], 0.3);
    const EvaluationRequest value_only{false, false, false};
    EXPECT_EQ(engine::evaluate(a, a.x0, value_only).evaluation.J, engine::evaluate(b, b.x0, value_only).evaluation.J);

    auto load_error = [](const std::string& assignment) {
        engine::Config config = engine::Config::load(kBeam);
        config.apply_override(assignment);
        try {
            (void)engine::load_case(config, host(), false);
        } catch (const ConfigError& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    const std::string unknown = load_error("pair3.x=0.3");
    EXPECT_NE(unknown.find("design variables: pair1.x, pair2.x"), std::string::npos) << unknown;
    EXPECT_NE(unknown.find("--set pair3.x=0.3"), std::string::npos) << unknown;
    const std::string typo = load_error("controler.alpha=30");
    EXPECT_NE(typo.find("did you mean controller.alpha?"), std::string::npos) << typo;
    const std::string outside = load_error("pair2.x=1.5");
    EXPECT_NE(outside.find("outside its bounds"), std::string::npos) << outside;

    engine::Config text = engine::Config::load(kBeam);
    EXPECT_THROW(text.apply_override("pair1.x=middle"), ConfigError);
}
