// flexloc compare CONFIG --optimizers mfd,ipopt,nlopt:LD_SLSQP,...: every optimizer on one case
// from the same start point(s). Every run is an in-process optimization with its own Case and
// Optimizer (cli/runs.hpp), so an optimizer's state never crosses runs, and DIR/runs/<optimizer>/<k>/
// holds the files a single run writes. The runs go on --jobs threads (default 1, so that their wall
// times compare) and across MPI ranks; the tables do not depend on how they were spread.
#include "cli/commands.hpp"
#include "cli/studies.hpp"
#include "cli/runs.hpp"
#include "cli/start_points.hpp"

#include "engine/cluster.hpp"
#include "engine/files.hpp"
#include "engine/progress.hpp"
#include "engine/scheduler.hpp"
#include "flexloc/engine/config.hpp"
#include "flexloc/engine/pipeline.hpp"
#include "flexloc/engine/plugin_host.hpp"
#include "flexloc/engine/provenance.hpp"
#include "engine/sweep.hpp"

#include "flexloc/errors.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <optional>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>

namespace flexloc::cli {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// One entry of --optimizers: a plugin, and for nlopt optionally its algorithm ("nlopt:LD_SLSQP").
struct OptimizerChoice {
    std::string label;      ///< as given, e.g. "nlopt:LD_SLSQP"
    std::string plugin;
    std::string algorithm;  ///< "" unless given after ':'
    std::vector<std::string> overrides;  ///< --set assignments that select it in the config
};

std::vector<std::string> split(const std::string& text, char sep) {
    std::vector<std::string> parts;
    std::stringstream ss(text);
    std::string item;
    while (std::getline(ss, item, sep)) {
        const auto b = item.find_first_not_of(" \t"), e = item.find_last_not_of(" \t");
        parts.push_back(b == std::string::npos ? "" : item.substr(b, e - b + 1));
    }
    return parts;
}

bool declares(const PluginDescriptor& d, const std::string& parameter) {
    return std::any_of(d.info.parameters.begin(), d.info.parameters.end(),
                       [&](const ParameterSpec& s) { return s.name == parameter; });
}

// Parses --optimizers and checks every choice by loading the case with it (a bad plugin or
// algorithm is reported before any run). The config's own [optimizer] settings are kept for its
// plugin; another plugin gets its defaults. --seed goes to every optimizer that declares `seed`.
std::vector<OptimizerChoice> parse_optimizers(const std::string& list, const engine::Config& config,
                                              const engine::PluginHost& host, unsigned seed) {
    const std::string configured = config.has("optimizer") ? config.plugin_name("optimizer", "gradient_descent") : "";
    std::vector<OptimizerChoice> out;
    for (const std::string& item : split(list, ',')) {
        const std::string usage = "give --optimizers as a comma-separated list such as mfd,ipopt,nlopt:LD_SLSQP "
                                  "(`flexloc plugins` lists the optimizers)";
        if (item.empty()) throw Error(fmt::format("--optimizers '{}': an empty entry ({})", list, usage));
        OptimizerChoice choice;
        choice.label = item;
        const auto colon = item.find(':');
        choice.plugin = item.substr(0, colon);
        if (colon != std::string::npos) choice.algorithm = item.substr(colon + 1);
        for (const OptimizerChoice& other : out)
            if (other.label == item) throw Error(fmt::format("--optimizers: '{}' is listed twice", item));
        const PluginDescriptor& d = host.find(choice.plugin, PluginKind::optimizer);
        if (!choice.algorithm.empty() && !declares(d, "algorithm"))
            throw Error(fmt::format("--optimizers: '{}': optimizer '{}' has no algorithm parameter ({})", item,
                                    choice.plugin, usage));
        std::map<std::string, std::string> settings;
        if (!choice.algorithm.empty()) settings["algorithm"] = fmt::format("\"{}\"", choice.algorithm);
        if (declares(d, "seed")) settings["seed"] = fmt::format("{}", seed);
        if (choice.plugin == configured) {
            for (const auto& [key, value] : settings) choice.overrides.push_back(fmt::format("optimizer.{}={}", key, value));
        } else {
            std::string table = fmt::format("optimizer={{plugin = \"{}\"", choice.plugin);
            for (const auto& [key, value] : settings) table += fmt::format(", {} = {}", key, value);
            choice.overrides.push_back(table + "}");
        }
        engine::Config check = config;
        for (const std::string& o : choice.overrides) check.apply_override(o);
        (void)engine::load_case(check, host, true);
        out.push_back(std::move(choice));
    }
    if (out.empty()) throw Error("--optimizers: no optimizer given");
    return out;
}

std::string number_or_dash(const json& v, const char* format_spec) {
    return v.is_number() ? fmt::format(fmt::runtime(format_spec), v.get<double>()) : std::string("-");
}

std::string yes_no(const json& v) { return v.is_boolean() ? (v.get<bool>() ? "yes" : "NO") : "-"; }

std::string join_numbers(const json& list, const char* sep) {
    std::vector<std::string> parts;
    if (list.is_array())
        for (const json& v : list) parts.push_back(engine::format_number(v.get<double>()));
    return fmt::format("{}", fmt::join(parts, sep));
}

}  // namespace

int cmd_compare(const Options& opt, const CompareOptions& copt) {
    const engine::Cluster& cluster = engine::Cluster::instance();
    const engine::PluginHost host(engine::PluginHost::default_directories(opt.executable));
    engine::Config config = engine::Config::load(opt.config);
    for (const std::string& o : opt.overrides) config.apply_override(o);
    const engine::Case c = engine::load_case(config, host, false);
    const std::vector<OptimizerChoice> choices = parse_optimizers(copt.optimizers, config, host, opt.seed);
    const std::vector<OptimizerChoice> global_choices =
        copt.global.empty() ? std::vector<OptimizerChoice>{} : parse_optimizers(copt.global, config, host, opt.seed);
    for (const OptimizerChoice& g : global_choices) {
        if (!declares(host.find(g.plugin, PluginKind::optimizer), "max_evaluations"))
            throw Error(fmt::format("--global: optimizer '{}' has no max_evaluations parameter, so it cannot be given the "
                                    "budget (use e.g. nlopt:GN_ISRES)",
                                    g.label));
        for (const OptimizerChoice& l : choices)
            if (l.label == g.label) throw Error(fmt::format("--global: '{}' is also in --optimizers", g.label));
    }
    // The budget comes from the local runs' results, which only the root rank holds.
    if (!global_choices.empty() && cluster.distributed())
        throw Error("--global runs in one process: start compare without mpirun (use --jobs for threads)");

    // The same start points for every optimizer; without --start-search each must be feasible.
    const Vec first = opt.x.empty() ? c.x0 : c.parse_design(opt.x);
    const std::vector<Vec> starts = choose_starts(c, first, opt.seed, copt.starts, opt.start_search);
    for (std::size_t k = 0; k < starts.size(); ++k)
        engine::require_feasible(c, starts[k], starts.size() == 1 ? "start point" : fmt::format("start point {}", k + 1));

    const fs::path dir = opt.output.empty() ? fs::path("out") / (fs::path(opt.config).stem().string() + "-compare")
                                            : fs::path(opt.output);
    std::optional<engine::ResultDirectory> results;
    if (cluster.root()) {
        results.emplace(dir, "compare", config.resolved_toml());
        fs::create_directories(dir / "runs");
        engine::write_text_atomic(dir / "config.toml", config.resolved_toml());
    }
    const int jobs = engine::resolve_jobs(copt.jobs);

    std::FILE* log = stderr;
    const bool verbose = cluster.root() && !copt.quiet;
    if (verbose) {
        fmt::print(log, "compare: {} optimizer{} x {} start point{} on {} ({} thread{}{})\n", choices.size(),
                   choices.size() == 1 ? "" : "s", starts.size(), starts.size() == 1 ? "" : "s", opt.config, jobs,
                   jobs == 1 ? "" : "s", cluster.distributed() ? fmt::format(" x {} MPI ranks", cluster.size()) : "");
        if (c.constraints) {
            fmt::print(log, "constraints: {} rows from {}\n", c.constraints->size(), fmt::join(c.constraint_plugins, ", "));
            for (std::size_t k = 0; k < starts.size(); ++k) {
                const std::string branches = c.constraints->describe_branches(starts[k]);
                if (!branches.empty())
                    fmt::print(log, "start {}: conditional constraints (kept for the whole run by the smooth optimizers; "
                                    "mfd re-chooses them at every point):\n{}\n", k + 1, branches);
            }
        }
    }

    // Start-major order: every optimizer on start 1, then on start 2, ...; the --global runs come
    // after them, since their budget is the evaluations the local runs spent.
    json runs = json::array();
    auto run_all = [&](const std::vector<std::pair<const OptimizerChoice*, std::size_t>>& plan,
                       const std::vector<std::string>& extra_overrides, const json& extra_fields) {
        std::vector<BatchRun> items;
        const std::size_t first = runs.size();
        for (const auto& [choice, k] : plan) {
            BatchRun item{config, starts[k], {}};
            for (const std::string& o : choice->overrides) item.config.apply_override(o);
            for (const std::string& o : extra_overrides) item.config.apply_override(o);
            std::string folder = choice->label;
            std::replace(folder.begin(), folder.end(), ':', '_');
            item.dir = dir / "runs" / folder / fmt::format("{}", k + 1);
            json row{{"optimizer", choice->label}, {"start", k + 1}, {"x0", engine::vector_json(starts[k])},
                     {"run_dir", item.dir.string()}};
            row.update(extra_fields);
            runs.push_back(std::move(row));
            items.push_back(std::move(item));
        }
        engine::Progress progress("compare", static_cast<std::int64_t>(items.size()), log, verbose);
        const std::vector<json> rows = run_batch(cluster, host, items, jobs, {opt.config, opt.seed}, false, opt.executable, progress);
        if (!cluster.root()) return false;
        progress.finish();
        for (std::size_t i = 0; i < rows.size(); ++i) {
            json& row = runs[first + i];
            for (const auto& [key, value] : rows[i].items())
                if (key != "x0") row[key] = value;
            if (verbose) {
                if (row["status"] == "ok")
                    fmt::print(log, "  {:<18} start {}: J = {:.9g}, {} evaluations, {:.2f} s\n", row["optimizer"].get<std::string>(),
                               row["start"].get<int>(), row["J"].get<double>(), row["f_evals"].get<int>(), row["wall_s"].get<double>());
                else
                    fmt::print(log, "  {:<18} start {}: failed: {}\n", row["optimizer"].get<std::string>(), row["start"].get<int>(),
                               row.value("message", std::string()));
            }
        }
        return true;
    };
    std::vector<std::pair<const OptimizerChoice*, std::size_t>> local_plan;
    for (std::size_t k = 0; k < starts.size(); ++k)
        for (const OptimizerChoice& choice : choices) local_plan.emplace_back(&choice, k);
    if (!run_all(local_plan, {}, json::object())) return 0;  // MPI ranks other than the root are done

    // --global: each once, from the first start, with the evaluation budget the local optimizers
    // spent on average over all starts (Sec. 7: the local method's results may be local minima).
    if (!global_choices.empty()) {
        long long budget = copt.global_budget;
        if (budget == 0) {
            long long total = 0;
            for (const json& r : runs)
                if (r["status"] == "ok") total += r["f_evals"].get<long long>();
            budget = std::max<long long>(1, std::llround(static_cast<double>(total) / static_cast<double>(choices.size())));
        }
        if (verbose)
            fmt::print(log, "global optimizers: {} evaluations each (max_evaluations; {})\n", budget,
                       copt.global_budget ? "--global-budget" : "the mean total f evaluations of the --optimizers");
        std::vector<std::pair<const OptimizerChoice*, std::size_t>> global_plan;
        for (const OptimizerChoice& choice : global_choices) global_plan.emplace_back(&choice, 0);
        run_all(global_plan, {fmt::format("optimizer.max_evaluations={}", budget)}, json{{"global", true}, {"budget", budget}});
    }

    // J relative to the best feasible, stable local result from the same start point (a global
    // run: relative to the best result of all runs).
    auto usable = [](const json& r) { return r["status"] == "ok" && r["feasible"] == true && r["closed_loop_stable"] == true; };
    std::map<int, double> best;
    std::optional<double> best_overall;
    for (const json& r : runs)
        if (usable(r)) {
            const double J = r["J"].get<double>();
            if (!best_overall || J < *best_overall) best_overall = J;
            if (r.value("global", false)) continue;
            const int k = r["start"].get<int>();
            if (!best.count(k) || J < best[k]) best[k] = J;
        }
    int failures = 0;
    for (json& r : runs) {
        const int k = r["start"].get<int>();
        if (r["status"] != "ok") {
            ++failures;
            for (const char* key : {"J", "x", "max_violation", "iterations", "f_evals", "g_evals", "wall_s", "stop_reason",
                                    "feasible", "element_counts_unchanged", "converged", "closed_loop_stable"})
                r[key] = nullptr;
        }
        const std::optional<double> reference =
            r.value("global", false) ? best_overall : best.count(k) ? std::optional<double>(best[k]) : std::nullopt;
        r["J_vs_best"] = r["J"].is_number() && reference ? json((r["J"].get<double>() - *reference) / std::abs(*reference))
                                                         : json(nullptr);
    }

    std::string csv = "optimizer,start";
    for (const std::string& v : c.variables) csv += ",x0_" + v;
    for (const std::string& v : c.variables) csv += "," + v;
    csv += ",J,J_vs_best,max_violation,feasible,element_counts_unchanged,iterations,f_evals,g_evals,wall_s,converged,"
           "closed_loop_stable,status,stop_reason\n";
    auto csv_value = [](const json& v) -> std::string {
        if (v.is_boolean()) return v.get<bool>() ? "1" : "0";
        if (v.is_number_integer()) return fmt::format("{}", v.get<long long>());
        if (v.is_number()) return engine::format_number(v.get<double>());
        return "";
    };
    for (const json& r : runs) {
        csv += fmt::format("{},{},{}", r["optimizer"].get<std::string>(), r["start"].get<int>(), join_numbers(r["x0"], ","));
        // Appended piecewise: GCC 12 warns falsely (-Wrestrict) on "," + std::string here.
        if (r["x"].is_array())
            csv.append(",").append(join_numbers(r["x"], ","));
        else
            csv.append(c.variables.size(), ',');
        for (const char* key : {"J", "J_vs_best", "max_violation", "feasible", "element_counts_unchanged", "iterations",
                                "f_evals", "g_evals", "wall_s", "converged", "closed_loop_stable"})
            csv.append(",").append(csv_value(r[key]));
        const std::string reason = r["stop_reason"].is_string() ? r["stop_reason"].get<std::string>() : r.value("message", std::string());
        csv += fmt::format(",{},{}\n", r["status"].get<std::string>(), engine::csv_field(reason));
    }
    engine::write_text_atomic(dir / "compare.csv", csv);
    json provenance = engine::provenance_json(c, host, opt.seed);
    // The optimizers' libraries, once each (every run's result.json has its full provenance).
    std::vector<OptimizerChoice> all_choices = choices;
    all_choices.insert(all_choices.end(), global_choices.begin(), global_choices.end());
    for (const OptimizerChoice& choice : all_choices) {
        const json optimizer = engine::plugin_json(host, choice.plugin, PluginKind::optimizer);
        if (std::find(provenance["plugins"].begin(), provenance["plugins"].end(), optimizer) == provenance["plugins"].end())
            provenance["plugins"].push_back(optimizer);
    }
    // Nothing here depends on --jobs or the MPI ranks: the files equal a serial run's but for wall_s.
    const json summary{{"config", opt.config}, {"optimizers", copt.optimizers}, {"global", copt.global},
                       {"starts", starts.size()}, {"provenance", provenance}, {"runs", runs}};
    engine::write_text_atomic(dir / "compare.json", summary.dump(2) + "\n");
    results->complete();

    // Per optimizer: how many of its runs reach the best J any run found (global search, issue 15).
    struct Tally {
        int runs = 0, reached = 0, failed = 0;
        long long f_evals = 0;
        std::optional<double> best_J;
    };
    std::vector<std::string> labels;
    std::map<std::string, Tally> tallies;
    for (const json& r : runs) {
        const std::string label = r["optimizer"].get<std::string>();
        if (!tallies.count(label)) labels.push_back(label);
        Tally& t = tallies[label];
        ++t.runs;
        if (r["status"] != "ok") {
            ++t.failed;
            continue;
        }
        t.f_evals += r["f_evals"].get<long long>();
        if (!usable(r)) continue;
        const double J = r["J"].get<double>();
        if (!t.best_J || J < *t.best_J) t.best_J = J;
        if (best_overall && J <= *best_overall + copt.reach_tolerance * std::abs(*best_overall)) ++t.reached;
    }
    std::string summary_csv = "optimizer,runs,reached_best,failed,best_J,best_J_vs_best,f_evals_total,f_evals_per_run\n";
    for (const std::string& label : labels) {
        const Tally& t = tallies[label];
        const std::string vs = t.best_J && best_overall
                                   ? engine::format_number((*t.best_J - *best_overall) / std::abs(*best_overall))
                                   : std::string();
        summary_csv += fmt::format("{},{},{},{},{},{},{},{}\n", label, t.runs, t.reached, t.failed,
                                   t.best_J ? engine::format_number(*t.best_J) : std::string(), vs, t.f_evals,
                                   engine::format_number(static_cast<double>(t.f_evals) / t.runs));
    }
    engine::write_text_atomic(dir / "summary.csv", summary_csv);

    if (opt.json) {
        std::cout << summary.dump(2) << "\n";
    } else {
        fmt::print("{:<18} {:>5} {:>14} {:>9} {:<30} {:>9} {:>8} {:>6} {:>5} {:>6} {:>6} {:>8}  {}\n", "optimizer", "start",
                   "J", "vs best", "x", "max viol", "feasible", "counts", "iter", "f", "g", "wall [s]", "stop reason");
        for (const json& r : runs) {
            std::string x = "-";  // 6 significant digits here; full precision in the files
            if (r["x"].is_array()) x = fmt::format("{:.6g}", fmt::join(r["x"].get<std::vector<double>>(), " "));
            std::string reason = r["stop_reason"].is_string() ? r["stop_reason"].get<std::string>()
                                                              : "FAILED: " + r.value("message", std::string());
            const std::string vs = r["J_vs_best"].is_number() ? fmt::format("{:+.2f}%", 100 * r["J_vs_best"].get<double>()) : "-";
            fmt::print("{:<18} {:>5} {:>14} {:>9} {:<30} {:>9} {:>8} {:>6} {:>5} {:>6} {:>6} {:>8}  {}\n",
                       r["optimizer"].get<std::string>(), r["start"].get<int>(), number_or_dash(r["J"], "{:.9g}"), vs, x,
                       number_or_dash(r["max_violation"], "{:.2g}"), yes_no(r["feasible"]),
                       r["element_counts_unchanged"].is_boolean() ? (r["element_counts_unchanged"].get<bool>() ? "same" : "CHANGED") : "-",
                       number_or_dash(r["iterations"], "{:.0f}"), number_or_dash(r["f_evals"], "{:.0f}"),
                       number_or_dash(r["g_evals"], "{:.0f}"), number_or_dash(r["wall_s"], "{:.3f}"), reason);
        }
        if (best_overall) {
            fmt::print("\nbest J of all runs {:.9g}; a run reaches it when J <= J_best (1 + {:g})\n", *best_overall,
                       copt.reach_tolerance);
            fmt::print("{:<18} {:>5} {:>8} {:>14} {:>9} {:>10} {:>8}\n", "optimizer", "runs", "reached", "best J", "vs best",
                       "f evals", "f / run");
            for (const std::string& label : labels) {
                const Tally& t = tallies[label];
                fmt::print("{:<18} {:>5} {:>8} {:>14} {:>9} {:>10} {:>8.0f}\n", label, t.runs, t.reached,
                           t.best_J ? fmt::format("{:.9g}", *t.best_J) : std::string("-"),
                           t.best_J ? fmt::format("{:+.2f}%", 100 * (*t.best_J - *best_overall) / std::abs(*best_overall))
                                    : std::string("-"),
                           t.f_evals, static_cast<double>(t.f_evals) / t.runs);
            }
        }
        fmt::print("results in {} (compare.csv, compare.json, summary.csv, runs/<optimizer>/<start>/)\n", dir.string());
    }
    if (!copt.no_plots) draw_plots(opt.executable, dir.string());  // J against evaluations, every optimizer
    if (failures > 0) {
        fmt::print(stderr, "flexloc: {} of {} runs failed (see {}/runs/*/*/run.log)\n", failures, runs.size(), dir.string());
        return kExitNumerical;
    }
    return 0;
}

}  // namespace flexloc::cli
