// flexloc run --starts K: K optimizations from start points drawn uniformly inside the bounds
// (a fixed seed makes them reproducible); every local result is kept in runs/<k>/, the best is
// named in summary.json. Runs are spread over threads and MPI ranks like sweep points.
#include "cli/studies.hpp"
#include "cli/child_run.hpp"
#include "cli/start_points.hpp"

#include "engine/cluster.hpp"
#include "engine/config.hpp"
#include "engine/pipeline.hpp"
#include "engine/plugin_host.hpp"
#include "engine/progress.hpp"
#include "engine/scheduler.hpp"
#include "engine/sweep.hpp"

#include "flexloc/errors.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

namespace flexloc::cli {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::string join_numbers(const Vec& x, const char* sep) {
    std::vector<std::string> parts;
    for (int i = 0; i < x.size(); ++i) parts.push_back(engine::format_number(x[i]));
    return fmt::format("{}", fmt::join(parts, sep));
}

}  // namespace

int cmd_multistart(const Options& opt, const StudyOptions& sopt) {
    engine::Cluster& cluster = engine::Cluster::instance();
    const engine::PluginHost host(engine::PluginHost::default_directories(opt.executable));
    engine::Config config = engine::Config::load(opt.config);
    for (const std::string& o : opt.overrides) config.apply_override(o);
    const engine::Case probe = engine::load_case(config, host, true);
    if (!opt.x.empty()) throw Error("--x and --starts do not combine: the starts are drawn inside the bounds (see --seed)");
    const fs::path dir = run_directory(opt);
    const int jobs = engine::resolve_jobs(sopt.jobs);
    if (cluster.root()) {
        fs::create_directories(dir / "runs");
        engine::write_text_atomic(dir / "config.toml", config.resolved_toml());
    }
    // Each start is its own `flexloc run` in a child process: optimizers keep state per run and
    // the child's run directory is exactly what a single run writes (history, result, plots).
    // With constraints and --start-search, every start is a feasible draw; otherwise a child run
    // refuses an infeasible start and that start is reported as failed.
    const std::vector<Vec> start_points = choose_starts(probe, probe.x0, opt.seed, sopt.starts, opt.start_search);
    std::vector<std::int64_t> starts;
    for (int k = 1; k <= sopt.starts; ++k) starts.push_back(k);
    const std::string config_copy = (dir / "config.toml").string();
    const bool log = cluster.root() && !sopt.quiet;
    engine::Progress progress("multi-start", sopt.starts, stderr, log);
    std::atomic<int> finished{0};
    std::map<std::int64_t, std::string> lines;
    if (cluster.distributed()) cluster.all_ok(true);  // config.toml exists before any rank reads it
    engine::run_distributed(
        cluster, starts, jobs, 1,
        [&](int, std::int64_t k) {
            const Vec& x0 = start_points[static_cast<std::size_t>(k - 1)];
            const fs::path run_dir = dir / "runs" / fmt::format("{}", k);
            json row = run_in_child(opt.executable, config_copy, {"--x", join_numbers(x0, ",")}, run_dir.string(), !sopt.no_plots);
            row["start"] = k;
            row["x0"] = std::vector<double>(x0.data(), x0.data() + x0.size());
            progress.update(++finished);
            return row.dump();
        },
        [&](const std::map<std::int64_t, std::string>& batch) { lines.insert(batch.begin(), batch.end()); });
    if (!cluster.root()) return 0;
    progress.finish();

    json runs = json::array();
    std::int64_t best = -1;
    double best_J = INFINITY;
    std::string csv = "start";
    for (const std::string& v : probe.variables) csv += ",x0_" + v;
    for (const std::string& v : probe.variables) csv += fmt::format(",{}", v);
    csv += ",J0,J,iterations,converged,closed_loop_stable,status\n";
    for (const auto& [k, line] : lines) {
        json row = json::parse(line);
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
            for (size_t i = 0; i < probe.variables.size(); ++i) csv += ",";
            csv += ",,,,,failed\n";
        }
        runs.push_back(row);
    }
    engine::write_text_atomic(dir / "summary.csv", csv);
    json summary{{"config", opt.config}, {"starts", sopt.starts}, {"seed", opt.seed}, {"variables", probe.variables}, {"runs", runs}};
    if (best >= 0) {
        summary["best"] = {{"start", best}, {"J", best_J}, {"run_dir", (dir / "runs" / fmt::format("{}", best)).string()}};
        // The best run's result at the top, so the directory reads like a single run's.
        fs::copy_file(dir / "runs" / fmt::format("{}", best) / "result.json", dir / "result.json", fs::copy_options::overwrite_existing);
        fs::copy_file(dir / "runs" / fmt::format("{}", best) / "history.csv", dir / "history.csv", fs::copy_options::overwrite_existing);
    }
    engine::write_text_atomic(dir / "summary.json", summary.dump(2) + "\n");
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
