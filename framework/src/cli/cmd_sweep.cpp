// flexloc sweep: J, closed-loop stability and gamma over a grid of design points (Figs. 6.5-6.6).
#include "cli/studies.hpp"

#include "engine/cluster.hpp"
#include "flexloc/engine/config.hpp"
#include "flexloc/engine/pipeline.hpp"
#include "flexloc/engine/plugin_host.hpp"
#include "engine/files.hpp"
#include "engine/progress.hpp"
#include "engine/scheduler.hpp"
#include "engine/sweep.hpp"
#include "flexloc/engine/provenance.hpp"

#include "flexloc/errors.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>

namespace flexloc::cli {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// Under MPI, at most this many points per rank in one round between two journal writes (a round
// lasts about engine::kRoundSeconds); in one process every point is journaled as it finishes.
constexpr std::int64_t kBatchPerRank = 64;

}  // namespace

int cmd_sweep(const Options& opt, const StudyOptions& sopt) {
    engine::Cluster& cluster = engine::Cluster::instance();
    const engine::PluginHost host(engine::PluginHost::default_directories(opt.executable));
    engine::Config config = engine::Config::load(opt.config);
    for (const std::string& o : opt.overrides) config.apply_override(o);
    const int jobs = engine::resolve_jobs(sopt.jobs);

    // One case per thread: plugin objects are not required to be thread-safe.
    std::vector<engine::Case> cases;
    cases.push_back(engine::load_case(config, host));
    const engine::SweepGrid grid = engine::make_grid(cases[0], sopt.grid);
    for (int t = 1; t < jobs; ++t) cases.push_back(engine::load_case(config, host));
    if (!sopt.run_dir.empty() && !fs::exists(fs::path(sopt.run_dir) / "history.csv"))
        throw Error(fmt::format("--run {}: not a run directory (no history.csv there)", sopt.run_dir));

    const fs::path dir = opt.output.empty() ? fs::path("out") / (fs::path(opt.config).stem().string() + "-sweep") : fs::path(opt.output);
    const std::string header = engine::sweep_header(cases[0]);
    std::string identity = config.resolved_toml() + "\n" + header;
    for (const engine::GridAxis& a : grid.axes)
        identity += fmt::format("\n{}={}:{}:{}", a.variable, engine::format_number(a.start), engine::format_number(a.stop), a.count);

    // Rank 0 owns the files; the others learn from it which points are left.
    std::optional<engine::SweepJournal> journal;
    std::optional<engine::ResultDirectory> status;
    std::map<std::int64_t, std::string> rows;
    std::vector<std::int64_t> pending;
    if (cluster.root()) {
        if (sopt.resume && sopt.force) throw engine::UsageError("sweep: --resume keeps an interrupted sweep's points, --force discards them: give one");
        if (!sopt.resume && !sopt.force && fs::exists(dir / "sweep.journal"))
            throw engine::UsageError(fmt::format("sweep: {} holds an interrupted sweep (sweep.journal): --resume continues it, --force "
                                         "discards its finished points, or give another -o",
                                         dir.string()));
        fs::create_directories(dir);
        journal.emplace(dir, identity);
        rows = journal->open(sopt.resume);
        // After the journal's lock: a sweep refused because another one writes the directory
        // must not touch that one's status.
        status.emplace(dir, "sweep", config.resolved_toml());
        for (std::int64_t k = 0; k < grid.size(); ++k)
            if (!rows.count(k)) pending.push_back(k);
        engine::write_text_atomic(dir / "config.toml", config.resolved_toml());
    }
    cluster.broadcast(pending);
    const std::int64_t resumed = grid.size() - static_cast<std::int64_t>(pending.size());

    std::vector<std::string> axis_text;
    for (const engine::GridAxis& a : grid.axes) axis_text.push_back(fmt::format("{} x {}", a.count, a.variable));
    const bool log = cluster.root() && !sopt.quiet;
    if (log) {
        fmt::print(stderr, "sweep {}: {} points ({}) on {} thread{}{}", opt.config, grid.size(), fmt::join(axis_text, ", "), jobs,
                   jobs == 1 ? "" : "s", cluster.distributed() ? fmt::format(" x {} MPI ranks", cluster.size()) : "");
        if (resumed > 0) fmt::print(stderr, ", {} already done", resumed);
        fmt::print(stderr, "\n");
    }

    engine::Progress progress("sweep", grid.size(), stderr, log);
    progress.start_from(resumed);
    std::atomic<std::int64_t> local_done{resumed};
    std::int64_t collected = resumed;
    const auto t0 = std::chrono::steady_clock::now();
    engine::run_distributed(
        cluster, pending, jobs, kBatchPerRank,
        [&](int worker, std::int64_t index) { return engine::evaluate_sweep_point(cases[static_cast<size_t>(worker)], grid, index).line; },
        [&](const std::map<std::int64_t, std::string>& batch) {
            std::vector<engine::SweepRow> batch_rows;
            for (const auto& [index, line] : batch) batch_rows.push_back({index, line});
            journal->append(batch_rows);
            rows.insert(batch.begin(), batch.end());
            collected += static_cast<std::int64_t>(batch.size());
            progress.update(collected);
        },
        [&] {
            // Per-point progress only where rank 0 sees every point itself.
            if (!cluster.distributed()) progress.update(++local_done);
        });
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!cluster.root()) return 0;
    progress.finish();
    journal->finish(header, rows, grid.size());

    // The grid minimum among stable, successful, feasible points. Columns: index, x..., J,
    // closed_loop_stable, stability_margin, gamma_min, gamma, max_violation, status, condition.
    std::int64_t best = -1;
    double best_J = INFINITY;
    int failed = 0, unstable = 0, infeasible = 0;
    const size_t nvar = cases[0].variables.size();
    for (const auto& [index, line] : rows) {
        std::vector<std::string> cells;
        size_t pos = 0;
        while (true) {
            const size_t comma = line.find(',', pos);
            cells.push_back(line.substr(pos, comma - pos));
            if (comma == std::string::npos) break;
            pos = comma + 1;
        }
        if (cells[nvar + 7] != "ok") {
            ++failed;
            continue;
        }
        if (cells[nvar + 2] != "1") ++unstable;
        const bool feasible = std::strtod(cells[nvar + 6].c_str(), nullptr) <= engine::kFeasibilityTolerance;
        if (!feasible) ++infeasible;
        const double J = std::stod(cells[nvar + 1]);
        if (cells[nvar + 2] == "1" && feasible && J < best_J) {
            best_J = J;
            best = index;
        }
    }
    json summary{{"config", opt.config}, {"variables", cases[0].variables}, {"points", grid.size()}, {"failed", failed},
                 {"unstable", unstable}, {"infeasible", infeasible}, {"jobs", jobs}, {"ranks", cluster.size()}, {"resumed_points", resumed},
                 {"wall_s", wall}, {"evaluations_per_s", wall > 0 ? static_cast<double>(pending.size()) / wall : 0.0}};
    json axes = json::array();
    for (const engine::GridAxis& a : grid.axes)
        axes.push_back({{"variable", a.variable}, {"start", a.start}, {"stop", a.stop}, {"count", a.count}, {"step", a.step()}});
    summary["axes"] = axes;
    summary["provenance"] = engine::provenance_json(cases[0], host, opt.seed);
    if (best >= 0) {
        const Vec xb = grid.point(best);
        summary["best"] = {{"index", best}, {"x", std::vector<double>(xb.data(), xb.data() + xb.size())}, {"J", best_J}};
    }
    if (!sopt.run_dir.empty()) summary["run"] = fs::absolute(sopt.run_dir).string();
    engine::write_text_atomic(dir / "sweep.json", summary.dump(2) + "\n");
    status->complete();

    if (opt.json) {
        std::cout << summary.dump(2) << "\n";
    } else {
        fmt::print("{} points in {:.3f} s ({:.0f} evaluations/s), {} failed, {} unstable, {} infeasible\n", grid.size(), wall,
                   summary["evaluations_per_s"].get<double>(), failed, unstable, infeasible);
        if (best >= 0) {
            const Vec xb = grid.point(best);
            std::vector<std::string> parts;
            for (size_t i = 0; i < nvar; ++i) parts.push_back(fmt::format("{} = {}", cases[0].variables[i], engine::format_number(xb[static_cast<int>(i)])));
            fmt::print("grid minimum J = {:.9g} at {}\n", best_J, fmt::join(parts, ", "));
        }
        fmt::print("results in {}\n", (dir / "sweep.csv").string());
    }
    if (!sopt.no_plots) {
        std::vector<std::string> extra;
        if (!sopt.run_dir.empty()) extra = {"--run", sopt.run_dir};
        draw_plots(opt.executable, dir.string(), extra);
    }
    return 0;
}

}  // namespace flexloc::cli
