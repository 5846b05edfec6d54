// flexloc study: one optimization per value of one config key (Figs. 6.9-6.12, e.g. the
// controller's alpha), each an in-process run (cli/runs.hpp) of the config with KEY=VALUE in
// DIR/runs/<k>/; a table
// (study.csv) and plots of the optimal locations and J against the value. Runs are spread over
// threads and MPI ranks like sweep points.
#include "cli/studies.hpp"
#include "cli/runs.hpp"

#include "engine/cluster.hpp"
#include "flexloc/engine/config.hpp"
#include "flexloc/engine/pipeline.hpp"
#include "flexloc/engine/plugin_host.hpp"
#include "engine/progress.hpp"
#include "engine/scheduler.hpp"
#include "engine/files.hpp"
#include "engine/sweep.hpp"
#include "flexloc/engine/provenance.hpp"

#include "flexloc/errors.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include <atomic>
#include <filesystem>
#include <iostream>
#include <optional>
#include <sstream>

namespace flexloc::cli {

namespace fs = std::filesystem;
using nlohmann::json;

int cmd_study(const Options& opt, const StudyOptions& sopt) {
    engine::Cluster& cluster = engine::Cluster::instance();
    if (sopt.vary.size() != 1) throw Error("study: give exactly one --vary KEY=V1,V2,... (e.g. controller.alpha=0.015,0.02)");
    const std::string& spec = sopt.vary[0];
    const size_t eq = spec.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == spec.size())
        throw Error(fmt::format("--vary {}: expected KEY=V1,V2,... (e.g. controller.alpha=0.015,0.02)", spec));
    const std::string key = spec.substr(0, eq);
    // Split at the commas between TOML values, so that inline tables and lists are single values.
    const std::vector<std::string> values = engine::split_value_list(spec.substr(eq + 1), "--vary " + spec);
    const engine::PluginHost host(engine::PluginHost::default_directories(opt.executable));
    engine::Config config = engine::Config::load(opt.config);
    for (const std::string& o : opt.overrides) config.apply_override(o);
    const fs::path dir = opt.output.empty() ? fs::path("out") / (fs::path(opt.config).stem().string() + "-study") : fs::path(opt.output);
    // Every value must make a valid case before any optimization starts.
    std::vector<BatchRun> items;
    std::optional<engine::Case> probe;
    for (size_t k = 1; k <= values.size(); ++k) {
        BatchRun item{config, Vec(), dir / "runs" / fmt::format("{}", k)};
        item.config.apply_override(key + "=" + values[k - 1]);
        const engine::Case c = engine::load_case(item.config, host, true);
        if (!probe) probe.emplace(c);
        items.push_back(std::move(item));
    }
    const std::vector<std::string> variables = probe->variables;
    std::optional<engine::ResultDirectory> status;
    if (cluster.root()) {
        status.emplace(dir, "study", config.resolved_toml());
        fs::create_directories(dir / "runs");
        engine::write_text_atomic(dir / "config.toml", config.resolved_toml());
    }
    engine::Progress progress("study", static_cast<std::int64_t>(values.size()), stderr, cluster.root() && !sopt.quiet);
    const std::vector<json> results =
        run_batch(cluster, host, items, engine::resolve_jobs(sopt.jobs), {opt.config, opt.seed}, !sopt.no_plots, opt.executable, progress);
    if (!cluster.root()) return 0;
    progress.finish();

    std::string csv = "index," + key;
    for (const std::string& v : variables) csv += fmt::format(",{}", v);
    csv += ",J0,J,iterations,converged,closed_loop_stable,status\n";
    json rows = json::array();
    for (size_t i = 0; i < results.size(); ++i) {
        const size_t k = i + 1;
        json row = results[i];
        row["value"] = values[i];
        csv += fmt::format("{},{}", k, engine::csv_field(row["value"].get<std::string>()));
        if (row["status"] == "ok") {
            for (const auto& v : row["x"]) csv += fmt::format(",{}", engine::format_number(v.get<double>()));
            csv += fmt::format(",{},{},{},{},{},ok\n", engine::format_number(row["J0"].get<double>()),
                               engine::format_number(row["J"].get<double>()), row["iterations"].get<int>(),
                               row["converged"].get<bool>() ? 1 : 0, row["closed_loop_stable"].get<bool>() ? 1 : 0);
        } else {
            for (size_t j = 0; j < variables.size(); ++j) csv += ",";
            csv += ",,,,,failed\n";
        }
        rows.push_back(row);
    }
    engine::write_text_atomic(dir / "study.csv", csv);
    // The provenance of the first value's case (each run's result.json has its own).
    const json summary{{"config", opt.config}, {"key", key}, {"values", values}, {"variables", variables},
                       {"provenance", engine::provenance_json(*probe, host, opt.seed)}, {"runs", rows}};
    engine::write_text_atomic(dir / "study.json", summary.dump(2) + "\n");
    status->complete();
    if (opt.json) {
        std::cout << summary.dump(2) << "\n";
    } else {
        for (const json& r : rows) {
            if (r["status"] == "ok")
                fmt::print("{} = {:<10} J = {:.9g}  x = {}\n", key, r["value"].get<std::string>(), r["J"].get<double>(), r["x"].dump());
            else
                fmt::print("{} = {:<10} failed: {}\n", key, r["value"].get<std::string>(), r.value("message", std::string()));
        }
        fmt::print("results in {}\n", (dir / "study.csv").string());
    }
    if (!sopt.no_plots) draw_plots(opt.executable, dir.string());
    return 0;
}

}  // namespace flexloc::cli
