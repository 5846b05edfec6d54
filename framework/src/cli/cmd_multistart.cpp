// flexloc run --starts K: K optimizations from start points drawn uniformly inside the bounds
// (a fixed seed makes them reproducible); every local result is kept in runs/<k>/, the best is
// named in summary.json. Runs are spread over threads and MPI ranks like sweep points.
#include "cli/studies.hpp"
#include "cli/runs.hpp"
#include "cli/start_points.hpp"

#include "engine/cluster.hpp"
#include "flexloc/engine/config.hpp"
#include "flexloc/engine/pipeline.hpp"
#include "flexloc/engine/plugin_host.hpp"
#include "engine/progress.hpp"
#include "engine/scheduler.hpp"
#include "engine/files.hpp"
#include "engine/sweep.hpp"
#include "flexloc/engine/provenance.hpp"
#include "flexloc/engine/run.hpp"

#include "flexloc/errors.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <optional>
#include <fstream>
#include <iostream>
#include <sstream>

namespace flexloc::cli {

namespace fs = std::filesystem;
using nlohmann::json;

int cmd_multistart(const Options& opt, const StudyOptions& sopt) {
    engine::Cluster& cluster = engine::Cluster::instance();
    const engine::PluginHost host(engine::PluginHost::default_directories(opt.executable));
    engine::Config config = engine::Config::load(opt.config);
    for (const std::string& o : opt.overrides) config.apply_override(o);
    const engine::Case probe = engine::load_case(config, host, true);
    if (!opt.x.empty()) throw Error("--x and --starts do not combine: the starts are drawn inside the bounds (see --seed)");
    const fs::path dir = run_directory(opt);
    const int jobs = engine::resolve_jobs(sopt.jobs);
    std::optional<engine::ResultDirectory> results;
    if (cluster.root()) {
        results.emplace(dir, "run --starts", config.resolved_toml());
        fs::create_directories(dir / "runs");
        engine::write_text_atomic(dir / "config.toml", config.resolved_toml());
    }
    // Each start is an in-process run with its own Case and Optimizer (cli/runs.hpp); its run
    // directory is what a single run writes (history, result, plots). With constraints and
    // --start-search every start is a feasible draw; otherwise an infeasible start is refused by
    // its run and reported as failed.
    const std::vector<Vec> start_points = choose_starts(probe, probe.x0, opt.seed, sopt.starts, opt.start_search);
    std::vector<BatchRun> items;
    for (int k = 1; k <= sopt.starts; ++k)
        items.push_back({config, start_points[static_cast<std::size_t>(k - 1)], dir / "runs" / fmt::format("{}", k)});
    const bool log = cluster.root() && !sopt.quiet;
    engine::Progress progress("multi-start", sopt.starts, stderr, log);
    const std::vector<json> rows = run_batch(cluster, host, items, jobs, {opt.config, opt.seed}, !sopt.no_plots, opt.executable, progress);
    if (!cluster.root()) return 0;
    progress.finish();
    json runs = json::array();
    std::int64_t best = -1;
    double best_J = INFINITY;
    std::string csv = "start";
    for (const std::string& v : probe.variables) csv += ",x0_" + v;
    for (const std::string& v : probe.variables) csv += fmt::format(",{}", v);
    csv += ",J0,J,iterations,converged,closed_loop_stable,status\n";
    for (std::size_t i = 0; i < rows.size(); ++i) {
        const std::int64_t k = static_cast<std::int64_t>(i + 1);
        json row = rows[i];
        row["start"] = k;
        row["x0"] = engine::vector_json(items[i].x0);
        csv += fmt::format("{}", k);
        for (const auto& v : row["x0"]) csv += fmt::format(",{}", engine::format_number(v.get<double>()));
        if (row["status"] == "ok") {
            for (const auto& v : row["x"]) csv += fmt::format(",{}", engine::format_number(v.get<double>()));
            csv += fmt::format(",{},{},{},{},{},ok\n", engine::format_number(row["J0"].get<double>()),
                               engine::format_number(row["J"].get<double>()), row["iterations"].get<int>(),
                               row["converged"].get<bool>() ? 1 : 0, row["closed_loop_stable"].get<bool>() ? 1 : 0);
            if (row["closed_loop_stable"].get<bool>() && row["J"].get<double>() < best_J) {
                best_J = row["J"].get<double>();
                best = k;
            }
        } else {
            for (size_t j = 0; j < probe.variables.size(); ++j) csv += ",";
            csv += ",,,,,failed\n";
        }
        runs.push_back(row);
    }
    engine::write_text_atomic(dir / "summary.csv", csv);
    json summary{{"config", opt.config}, {"starts", sopt.starts}, {"seed", opt.seed}, {"variables", probe.variables},
                 {"provenance", engine::provenance_json(probe, host, opt.seed)}, {"runs", runs}};
    if (best >= 0) {
        summary["best"] = {{"start", best}, {"J", best_J}, {"run_dir", (dir / "runs" / fmt::format("{}", best)).string()}};
        // The best run's result at the top, so the directory reads like a single run's.
        for (const char* file : {"result.json", "history.csv"})
            engine::copy_file_atomic(dir / "runs" / fmt::format("{}", best) / file, dir / file);
    }
    engine::write_text_atomic(dir / "summary.json", summary.dump(2) + "\n");
    results->complete();
    if (opt.json) {
        std::cout << summary.dump(2) << "\n";
    } else {
        for (const json& r : runs) {
            if (r["status"] == "ok")
                fmt::print("start {:>3}: J = {:.9g}  x = {}\n", r["start"].get<int>(), r["J"].get<double>(), r["x"].dump());
            else
                fmt::print("start {:>3}: failed: {}\n", r["start"].get<int>(), r.value("message", std::string()));
        }
        if (best >= 0) fmt::print("best: start {} with J = {:.9g}; results in {}\n", best, best_J, dir.string());
    }
    if (best < 0) {
        fmt::print(stderr, "flexloc: every start failed (see {}/runs/*/run.log)\n", dir.string());
        return kExitNumerical;
    }
    if (!sopt.no_plots) draw_plots(opt.executable, dir.string());
    return 0;
}

}  // namespace flexloc::cli
