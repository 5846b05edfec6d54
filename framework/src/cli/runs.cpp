#include "cli/runs.hpp"

#include "cli/commands.hpp"
#include "cli/studies.hpp"

#include "engine/files.hpp"
#include "engine/scheduler.hpp"
#include "flexloc/engine/export.hpp"
#include "flexloc/engine/provenance.hpp"

#include "flexloc/errors.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>
#include <optional>
#include <unistd.h>

namespace flexloc::cli {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// The run log's account of the constraints: how many, and the branch of every conditional one
// when the optimizer keeps the start point's branches (Sec. 3.4; mfd re-chooses them).
void print_constraint_log(std::FILE* out, const engine::Case& c, const Optimizer& optimizer, const Vec& x0) {
    fmt::print(out, "constraints: {} rows from {} (start point feasible)\n", c.constraints->size(),
               fmt::join(c.constraint_plugins, ", "));
    const std::string branches = c.constraints->describe_branches(x0);
    if (branches.empty()) return;
    if (optimizer.keeps_start_branches())
        fmt::print(out, "conditional constraints: {} keeps the branches of the start point for the whole run:\n{}\n",
                   c.optimizer_plugin, branches);
    else
        fmt::print(out, "conditional constraints: {} re-chooses the branches at every point; at the start point:\n{}\n",
                   c.optimizer_plugin, branches);
}

}  // namespace

RecordedRun record_run(const engine::Config& config, const engine::PluginHost& host, const engine::Case& c, const Vec& x0,
                       const fs::path& dir, const RunLabels& labels, std::FILE* log, bool show_start) {
    const std::shared_ptr<Optimizer> optimizer = engine::create_optimizer(c, host);
    const bool tty = log && isatty(fileno(log));
    std::optional<engine::ResultDirectory> results;
    std::optional<engine::LineWriter> history;
    engine::OptimizeOptions options;
    options.x0 = x0;
    options.on_start = [&](double J0) {
        results.emplace(dir, "run", config.resolved_toml());
        engine::write_text_atomic(dir / "config.toml", config.resolved_toml());
        history.emplace(dir / "history.csv");
        history->write_line(engine::history_header(c));
        if (!log) return;
        fmt::print(log, "optimizing {} with {} ({} variables), J0 = {:.9g}\n", labels.config, c.optimizer_plugin,
                   c.variables.size(), J0);
        if (show_start) fmt::print(log, "start point {}\n", join_x(c.variables, x0.size() ? x0 : c.x0));
        if (c.constraints) print_constraint_log(log, c, *optimizer, x0.size() ? x0 : c.x0);
        fmt::print(log, "{:>5} {:>16} {:>12} {:>12} {:>6}  x\n", "iter", "J", "|grad|", "step", "evals");
    };
    options.on_iteration = [&](const IterationRecord& rec) {
        history->write_line(engine::history_row(rec));
        if (!log) return;
        std::vector<std::string> xs;
        for (int i = 0; i < rec.x.size(); ++i) xs.push_back(fmt::format("{:.6f}", rec.x[i]));
        fmt::print(log, "{:>5} {:>16.9g} {:>12.4e} {:>12.4e} {:>6}  {}\n", rec.iteration, rec.J, rec.gradient_norm, rec.step,
                   rec.f_evals, fmt::join(xs, " "));
        if (tty) std::fflush(log);
    };
    RecordedRun run;
    run.result = engine::optimize(c, *optimizer, options);
    if (history) history->close();
    run.result_json = engine::result_json(c, run.result);
    run.result_json["config"] = labels.config;
    run.result_json["provenance"] = engine::provenance_json(c, host, labels.seed);
    // The state-space exports of the start and the optimum (start.mat, optimum.mat).
    json exports = json::array();
    for (const std::string& path : engine::write_run_exports(c, dir.string(), run.result.x0, run.result.optimization.x))
        exports.push_back(fs::path(path).filename().string());
    run.result_json["exports"] = exports;
    engine::write_text_atomic(dir / "result.json", run.result_json.dump(2) + "\n");
    results->complete();
    return run;
}

namespace {

// One item of a batch: a fresh case and optimizer, the run directory with run.log, one row.
json run_item(const engine::PluginHost& host, const BatchRun& item, const RunLabels& labels, bool plots,
              const std::string& executable) {
    fs::create_directories(item.dir);
    const fs::path log_path = item.dir / "run.log";
    std::unique_ptr<std::FILE, int (*)(std::FILE*)> log(std::fopen(log_path.c_str(), "w"), &std::fclose);
    if (!log) throw Error(fmt::format("cannot write {}", log_path.string()));
    json row;
    try {
        const engine::Case c = engine::load_case(item.config, host, true);
        const RecordedRun run = record_run(item.config, host, c, item.x0, item.dir, labels, log.get(), true);
        for (const char* key : {"x0", "x", "J0", "J", "iterations", "converged", "closed_loop_stable", "f_evals", "g_evals",
                                "wall_s", "stop_reason", "max_violation", "feasible", "element_counts_unchanged"})
            row[key] = run.result_json.value(key, json());
        row["status"] = "ok";
    } catch (const std::exception& e) {
        const ErrorReport report = report_error(e);
        fmt::print(log.get(), "flexloc: {}\n", report.message);
        row = json{{"status", "failed"}, {"message", report.message}};
    }
    // run.log is buffered: a full disk may show only when the buffer is written out.
    std::FILE* log_file = log.release();
    errno = 0;
    int log_error = std::fflush(log_file) != 0 || std::ferror(log_file) ? (errno ? errno : EIO) : 0;
    if (std::fclose(log_file) != 0 && log_error == 0) log_error = errno;
    if (log_error) throw Error(fmt::format("cannot write {}: {}", log_path.string(), std::strerror(log_error)));
    if (plots && row["status"] == "ok") draw_plots(executable, item.dir.string());
    return row;
}

}  // namespace

std::vector<json> run_batch(const engine::Cluster& cluster, const engine::PluginHost& host, const std::vector<BatchRun>& items,
                            int jobs, const RunLabels& labels, bool plots, const std::string& executable,
                            engine::Progress& progress) {
    std::vector<std::int64_t> indices;
    for (std::size_t k = 0; k < items.size(); ++k) indices.push_back(static_cast<std::int64_t>(k));
    std::atomic<std::int64_t> finished{0};
    std::vector<json> rows;
    std::map<std::int64_t, json> by_index;
    // One batch: every rank takes every size()-th item and its threads take the next free item,
    // so a long run does not hold up the others. Each result crosses ranks as one line of JSON
    // (dump() escapes newlines inside strings).
    engine::run_distributed(
        cluster, indices, jobs, std::max<std::int64_t>(1, static_cast<std::int64_t>(items.size())),
        [&](int, std::int64_t k) {
            const json row = run_item(host, items[static_cast<std::size_t>(k)], labels, plots, executable);
            progress.update(++finished);
            return row.dump();
        },
        [&](const std::map<std::int64_t, std::string>& batch) {
            // Results arrive as they finish (one at a time in one process): keep them in item order.
            for (const auto& [k, line] : batch) by_index.emplace(k, json::parse(line));
        });
    for (auto& [k, row] : by_index) rows.push_back(std::move(row));
    return rows;
}

}  // namespace flexloc::cli
