// flexloc study: one optimization per value of one config key (Figs. 6.9-6.12, e.g. the
// controller's alpha), each a `flexloc run` with --set KEY=VALUE in DIR/runs/<k>/; a table
// (study.csv) and plots of the optimal locations and J against the value. Runs are spread over
// threads and MPI ranks like sweep points.
#include "cli/studies.hpp"
#include "cli/child_run.hpp"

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
#include <filesystem>
#include <iostream>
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
    std::vector<std::string> values;
    std::stringstream ss(spec.substr(eq + 1));
    for (std::string v; std::getline(ss, v, ',');) {
        if (v.empty()) throw Error(fmt::format("--vary {}: empty value in the list", spec));
        values.push_back(v);
    }
    const engine::PluginHost host(engine::PluginHost::default_directories(opt.executable));
    engine::Config config = engine::Config::load(opt.config);
    for (const std::string& o : opt.overrides) config.apply_override(o);
    // Every value must make a valid case before any optimization starts.
    std::vector<std::string> variables;
    for (const std::string& v : values) {
        engine::Config probe = config;
        probe.apply_override(key + "=" + v);
        variables = engine::load_case(probe, host, true).variables;
    }
    const fs::path dir = opt.output.empty() ? fs::path("out") / (fs::path(opt.config).stem().string() + "-study") : fs::path(opt.output);
    if (cluster.root()) {
        fs::create_directories(dir / "runs");
        engine::write_text_atomic(dir / "config.toml", config.resolved_toml());
    }
    if (cluster.distributed()) cluster.all_ok(true);  // config.toml exists before any rank reads it
    const std::string config_copy = (dir / "config.toml").string();
    std::vector<std::int64_t> items;
    for (size_t k = 1; k <= values.size(); ++k) items.push_back(static_cast<std::int64_t>(k));
    engine::Progress progress("study", static_cast<std::int64_t>(values.size()), stderr, cluster.root() && !sopt.quiet);
    std::atomic<int> finished{0};
    std::map<std::int64_t, std::string> lines;
    engine::run_distributed(
        cluster, items, engine::resolve_jobs(sopt.jobs), 1,
        [&](int, std::int64_t k) {
            const std::string& value = values[static_cast<size_t>(k - 1)];
            json row = run_in_child(opt.executable, config_copy, {"--set", key + "=" + value},
                                    (dir / "runs" / fmt::format("{}", k)).string(), !sopt.no_plots);
            row["value"] = value;
            progress.update(++finished);
            return row.dump();
        },
        [&](const std::map<std::int64_t, std::string>& batch) { lines.insert(batch.begin(), batch.end()); });
    if (!cluster.root()) return 0;
    progress.finish();

    std::string csv = "index," + key;
    for (const std::string& v : variables) csv += fmt::format(",{}", v);
    csv += ",J0,J,iterations,converged,closed_loop_stable,status\n";
    json rows = json::array();
    for (const auto& [k, line] : lines) {
        const json row = json::parse(line);
        csv += fmt::format("{},{}", k, row["value"].get<std::string>());
        if (row["status"] == "ok") {
            for (const auto& v : row["x"]) csv += fmt::format(",{}", engine::format_number(v.get<double>()));
            csv += fmt::format(",{},{},{},{},{},ok\n", engine::format_number(row["J0"].get<double>()),
                               engine::format_number(row["J"].get<double>()), row["iterations"].get<int>(),
                               row["converged"].get<bool>() ? 1 : 0, row["closed_loop_stable"].get<bool>() ? 1 : 0);
        } else {
            for (size_t i = 0; i < variables.size(); ++i) csv += ",";
            csv += ",,,,,failed\n";
        }
        rows.push_back(row);
    }
    engine::write_text_atomic(dir / "study.csv", csv);
    const json summary{{"config", opt.config}, {"key", key}, {"values", values}, {"variables", variables}, {"runs", rows}};
    engine::write_text_atomic(dir / "study.json", summary.dump(2) + "\n");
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
