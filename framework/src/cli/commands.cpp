#include "cli/commands.hpp"
#include "cli/runs.hpp"
#include "cli/start_points.hpp"
#include "cli/studies.hpp"

#include "flexloc/engine/config.hpp"
#include "flexloc/engine/pipeline.hpp"
#include "flexloc/engine/run.hpp"
#include "flexloc/engine/plugin_host.hpp"
#include "flexloc/engine/provenance.hpp"

#include "flexloc/errors.hpp"
#include "flexloc/plugin.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <unistd.h>

namespace flexloc::cli {

using nlohmann::json;
namespace fs = std::filesystem;

namespace {

engine::PluginHost make_host(const Options& opt) {
    return engine::PluginHost(engine::PluginHost::default_directories(opt.executable));
}

engine::Config load_config(const Options& opt) {
    engine::Config config = engine::Config::load(opt.config);
    for (const std::string& o : opt.overrides) config.apply_override(o);
    return config;
}

// What every case command starts from: the plugins, the config with its overrides, the case.
struct LoadedCase {
    engine::PluginHost host;
    engine::Config config;
    engine::Case c;
    LoadedCase(const Options& opt, bool need_optimizer)
        : host(make_host(opt)), config(load_config(opt)), c(engine::load_case(config, host, need_optimizer)) {}
};

std::string param_default(const ParameterValue& v) {
    struct Visitor {
        std::string operator()(std::monostate) const { return "(required)"; }
        std::string operator()(double d) const { return fmt::format("{:g}", d); }
        std::string operator()(long long i) const { return fmt::format("{}", i); }
        std::string operator()(bool b) const { return b ? "true" : "false"; }
        std::string operator()(const std::string& s) const { return "\"" + s + "\""; }
        std::string operator()(const std::vector<double>& l) const { return fmt::format("[{:g}]", fmt::join(l, ", ")); }
        std::string operator()(const TransferFunction& tf) const {
            if (tf.den.size() == 1 && tf.num.size() == 1) return fmt::format("{:g}", tf.num[0] / tf.den[0]);
            return fmt::format("{{num = [{:g}], den = [{:g}]}}", fmt::join(tf.num, ", "), fmt::join(tf.den, ", "));
        }
    };
    return std::visit(Visitor{}, v);
}

std::string range_text(const ParameterSpec& s) {
    std::string r;
    if (s.min) r += fmt::format("{} {:g}", s.min_exclusive ? ">" : ">=", *s.min);
    if (s.max) r += fmt::format("{}{} {:g}", r.empty() ? "" : ", ", s.max_exclusive ? "<" : "<=", *s.max);
    if (!s.choices.empty()) r += fmt::format("one of {}", fmt::join(s.choices, ", "));
    return r;
}

// One parameter as `plugins --json` lists it: typed default (null when required), bounds, choices.
json spec_json(const ParameterSpec& s) {
    json j{{"name", s.name}, {"type", to_string(s.type)}, {"default", engine::parameter_json(s.default_value)},
           {"unit", s.unit}, {"description", s.description}, {"required", s.required()}};
    if (s.min) {
        j["min"] = *s.min;
        j["min_exclusive"] = s.min_exclusive;
    }
    if (s.max) {
        j["max"] = *s.max;
        j["max_exclusive"] = s.max_exclusive;
    }
    if (!s.choices.empty()) j["choices"] = s.choices;
    return j;
}

void print_specs(const char* title, const std::vector<ParameterSpec>& specs) {
    if (specs.empty()) return;
    fmt::print("    {}:\n", title);
    for (const ParameterSpec& s : specs) {
        const std::string range = range_text(s);
        fmt::print("      {:<16} {:<17} default {:<14} {:<8} {}{}\n", s.name, to_string(s.type), param_default(s.default_value),
                   s.unit.empty() ? "-" : s.unit, s.description, range.empty() ? "" : " (" + range + ")");
    }
}

// A table entry as the thesis prints Tables 6.3-6.5 (9 decimals); outside [1e-9, 1e12), where
// fixed decimals would lose it, in exponent form.
std::string table_number(double v) {
    const double a = std::abs(v);
    return v == 0.0 || (a >= 1e-9 && a < 1e12) ? fmt::format("{:.9f}", v) : fmt::format("{:.9e}", v);
}

// Every table the objective returned, by its own labels: title, a header of column labels, one
// line per row (label, values right-aligned under their column's label).
void print_tables(const Evaluation& ev) {
    for (const auto& [key, t] : ev.tables) {
        size_t label_width = 0;
        for (const std::string& r : t.rows) label_width = std::max(label_width, r.size());
        std::vector<size_t> widths;
        for (const std::string& c : t.columns) widths.push_back(std::max<size_t>(c.size(), 16) + 2);
        fmt::print("\n{}\n  {:<{}}", t.title, "", label_width);
        for (size_t j = 0; j < t.columns.size(); ++j) fmt::print("{:>{}}", t.columns[j], widths[j]);
        fmt::print("\n");
        for (size_t i = 0; i < t.rows.size(); ++i) {
            fmt::print("  {:<{}}", t.rows[i], label_width);
            for (size_t j = 0; j < t.columns.size(); ++j)
                fmt::print("{:>{}}", table_number(t.values(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j))), widths[j]);
            fmt::print("\n");
        }
    }
}

// `eval --json` "tables": {"<key>": {"title", "columns", "rows", "values": [[row 1], ...]}}.
json tables_json(const std::map<std::string, Table>& tables) {
    json out = json::object();
    for (const auto& [key, t] : tables) {
        json values = json::array();
        for (Eigen::Index i = 0; i < t.values.rows(); ++i) values.push_back(engine::vector_json(Vec(t.values.row(i).transpose())));
        out[key] = {{"title", t.title}, {"columns", t.columns}, {"rows", t.rows}, {"values", values}};
    }
    return out;
}

json evaluation_json(const engine::Case& c, const Vec& x, const engine::PipelineResult& r, bool tables) {
    const Evaluation& ev = r.evaluation;
    json j{{"structure", c.structure_plugin}, {"controller", c.controller_plugin}, {"variables", c.variables},
           {"x", engine::vector_json(x)}, {"J", ev.J}, {"gradient", engine::vector_json(ev.gradient)},
           {"closed_loop_stable", ev.closed_loop_stable}, {"stability_margin", ev.stability_margin},
           {"warnings", ev.warnings}, {"notes", ev.notes}, {"weighting", c.weighting_plugin},
           {"weighting_notes", c.weighting->notes()}};
    j["gamma_min"] = ev.scalars.count("gamma_min") ? json(ev.scalars.at("gamma_min")) : json(nullptr);
    for (const auto& [k, v] : ev.scalars) j[k] = v;
    if (tables) j["tables"] = tables_json(ev.tables);
    return j;
}

Vec design_point(const engine::Case& c, const Options& opt) { return opt.x.empty() ? c.x0 : c.parse_design(opt.x); }

}  // namespace

std::string join_x(const std::vector<std::string>& names, const Vec& x) {
    std::vector<std::string> parts;
    for (int i = 0; i < x.size(); ++i) parts.push_back(fmt::format("{} = {:.6g}", names[i], x[i]));
    return fmt::format("{}", fmt::join(parts, ", "));
}

ErrorReport report_error(const std::exception& e) {
    if (const auto* u = dynamic_cast<const engine::UsageError*>(&e)) return {kExitUsage, fmt::format("usage error: {}", u->what())};
    if (const auto* c = dynamic_cast<const ConfigError*>(&e)) return {kExitConfig, fmt::format("config error: {}", c->what())};
    if (const auto* n = dynamic_cast<const NumericalError*>(&e))
        return {kExitNumerical, fmt::format("numerical failure [{}]: {}", n->condition(), n->what())};
    if (const auto* p = dynamic_cast<const PluginError*>(&e)) return {kExitConfig, fmt::format("plugin error: {}", p->what())};
    return {kExitError, fmt::format("error: {}", e.what())};
}

int cmd_plugins(const Options& opt) {
    const engine::PluginHost host = make_host(opt);
    std::vector<PluginInfo> infos = host.plugins();
    if (!opt.plugin_name.empty()) {
        std::vector<std::string> names;
        for (const PluginInfo& p : infos) names.push_back(p.name);
        std::erase_if(infos, [&](const PluginInfo& p) { return p.name != opt.plugin_name; });
        if (infos.empty()) {
            const std::string close = engine::closest_match(opt.plugin_name, names);
            fmt::print(stderr, "flexloc: no plugin named '{}'{} (`flexloc plugins` lists them)\n", opt.plugin_name,
                       close.empty() ? "" : fmt::format("; did you mean '{}'?", close));
            return kExitUsage;
        }
    }
    // Load warnings go first (on stderr) so that they never interleave with the listing.
    for (const auto& f : host.failures())
        fmt::print(stderr, "warning: could not load {} ({}): {}\n", f.path, f.symbol, f.reason);
    if (opt.json) {
        json out = json::array();
        for (const PluginInfo& p : infos) {
            json j{{"name", p.name}, {"kind", to_string(p.kind)}, {"version", p.version}, {"description", p.description},
                   {"library", host.library_path(p.name, p.kind)}};
            for (auto [key, specs] : {std::pair{"parameters", &p.parameters}, std::pair{"pair_parameters", &p.pair_parameters},
                                      std::pair{"disturbance_parameters", &p.disturbance_parameters}}) {
                j[key] = json::array();
                for (const ParameterSpec& s : *specs) j[key].push_back(spec_json(s));
            }
            out.push_back(j);
        }
        json failures = json::array();
        for (const auto& f : host.failures()) failures.push_back({{"path", f.path}, {"symbol", f.symbol}, {"reason", f.reason}});
        std::cout << json{{"plugins", out}, {"failures", failures}}.dump(2) << "\n";
        return 0;
    }
    if (opt.plugin_name.empty()) fmt::print("plugin directories: {}\n", fmt::join(host.directories(), ":"));
    for (const PluginInfo& p : infos) {
        fmt::print("{}{} {} (v{})\n  {}\n", opt.plugin_name.empty() ? "\n" : "", to_string(p.kind), p.name, p.version,
                   p.description);
        print_specs("parameters", p.parameters);
        print_specs("[[actuator]] keys", p.pair_parameters);
        print_specs(p.kind == PluginKind::structure ? "[[disturbance]] keys (plus the weighting's, e.g. weight)"
                                                    : "[[disturbance]] keys",
                    p.disturbance_parameters);
    }
    return 0;
}

int cmd_validate(const Options& opt) {
    const LoadedCase loaded(opt, false);  // the optimizer section is validated when present
    const engine::Case& c = loaded.c;
    if (opt.json) {
        std::cout << json{{"valid", true}, {"structure", c.structure_plugin}, {"controller", c.controller_plugin},
                          {"optimizer", c.optimizer_plugin}, {"weighting", c.weighting_plugin},
                          {"weighting_notes", c.weighting->notes()}, {"variables", c.variables}, {"x0", engine::vector_json(c.x0)},
                          {"constraints", c.constraints ? c.constraints->names() : std::vector<std::string>{}},
                          {"start_violations", engine::violated_constraints(c, c.x0)}}
                         .dump(2)
                  << "\n";
    } else {
        fmt::print("{}: valid\n  structure {} ({} design variables: {})\n  controller {}\n", opt.config, c.structure_plugin,
                   c.variables.size(), fmt::join(c.variables, ", "), c.controller_plugin);
        fmt::print("  weights {}\n", c.weighting_plugin);
        for (const std::string& note : c.weighting->notes()) fmt::print("    {}\n", note);
        if (!c.optimizer_plugin.empty()) fmt::print("  optimizer {}\n", c.optimizer_plugin);
        if (c.constraints) {
            fmt::print("  constraints {} rows from {}\n", c.constraints->size(), fmt::join(c.constraint_plugins, ", "));
            const std::vector<std::string> violated = engine::violated_constraints(c, c.x0);
            if (!violated.empty())
                fmt::print("  warning: the start point violates {}\n", fmt::join(violated, "; "));
        }
    }
    return 0;
}

int cmd_eval(const Options& opt) {
    const LoadedCase loaded(opt, false);
    const engine::Case& c = loaded.c;
    const Vec x = design_point(c, opt);
    EvaluationRequest request;
    request.gradient = true;
    request.tables = opt.tables;
    request.report = true;
    const engine::PipelineResult r = engine::evaluate(c, x, request);
    if (opt.json) {
        std::cout << evaluation_json(c, x, r, opt.tables).dump(2) << "\n";
        return 0;
    }
    const Evaluation& ev = r.evaluation;
    fmt::print("case        {}\nstructure   {} ({} modes)\nweights     {}\n", opt.config, c.structure_plugin, r.modal.modes(),
               c.weighting_plugin);
    for (const std::string& note : c.weighting->notes()) fmt::print("            {}\n", note);
    fmt::print("controller  {}\n", c.controller_plugin);
    fmt::print("x           {}\n", join_x(c.variables, x));
    fmt::print("J = H2^2    {:.9g}\n", ev.J);
    for (int i = 0; i < ev.gradient.size(); ++i) fmt::print("dJ/d{:<8} {:.9g}\n", c.variables[i], ev.gradient[i]);
    fmt::print("closed loop {} (max Re lambda = {:.6g})\n", ev.closed_loop_stable ? "stable" : "UNSTABLE", ev.stability_margin);
    // Scalars under their keys (the names in --json and Python), in one aligned column; the host's
    // own closed_loop_hinf also says what it is.
    std::size_t width = 11;
    for (const auto& [k, v] : ev.scalars) width = std::max(width, k.size());
    for (const auto& [k, v] : ev.scalars)
        fmt::print("{:<{}} {:.9g}{}\n", k, width, v, k == "closed_loop_hinf" ? "  (closed-loop H-infinity norm of w -> z)" : "");
    for (const std::string& w : ev.warnings) fmt::print("warning: {}\n", w);
    for (const std::string& n : ev.notes) fmt::print("note: {}\n", n);
    if (opt.tables) print_tables(ev);
    return 0;
}

int cmd_modes(const Options& opt) {
    const LoadedCase loaded(opt, false);
    const engine::Case& c = loaded.c;
    const Vec x = design_point(c, opt);
    const ModalPlant m = c.structure->modal_plant(x, false);
    if (opt.json) {
        std::cout << json{{"x", engine::vector_json(x)}, {"omega", engine::vector_json(m.omega.value)}, {"zeta", engine::vector_json(m.zeta)}}.dump(2) << "\n";
        return 0;
    }
    fmt::print("{:>5} {:>16} {:>14} {:>10}\n", "mode", "omega [rad/s]", "f [Hz]", "zeta");
    for (int i = 0; i < m.modes(); ++i)
        fmt::print("{:>5} {:>16.8g} {:>14.8g} {:>10.4g}\n", i + 1, m.omega.value[i], m.omega.value[i] / (2 * M_PI), m.zeta[i]);
    return 0;
}

int cmd_check_gradient(const Options& opt) {
    const LoadedCase loaded(opt, false);
    const engine::Case& c = loaded.c;
    const Vec x = design_point(c, opt);
    EvaluationRequest with_gradient;
    const engine::PipelineResult r = engine::evaluate(c, x, with_gradient);
    EvaluationRequest value_only;
    value_only.gradient = false;
    const Vec& g = r.evaluation.gradient;
    json rows = json::array();
    double worst = 0.0;
    if (!opt.json) fmt::print("{:<12} {:>18} {:>18} {:>12} {:>12} {:>12}\n", "variable", "analytic", "central FD", "FD uncert.", "abs error", "rel error");
    for (int i = 0; i < x.size(); ++i) {
        // Ridders' extrapolation: central differences at steps h0, h0/1.4, h0/1.4^2, ... extrapolated
        // to h -> 0 in a Neville tableau; the entry with the smallest error estimate is taken and
        // that estimate is reported as the finite difference's own uncertainty. --step fixes h0.
        const double scale = std::max(1.0, std::abs(x[i]));
        double h = opt.step > 0 ? opt.step : 2e-3 * scale;
        h = std::min(h, 0.24 * (c.bounds.upper[i] - c.bounds.lower[i]));
        // Keep the stencil inside the bounds by moving its centre; the analytic gradient at the
        // centre then stands in for x's in the comparison (same variable, same code path).
        const double centre = std::clamp(x[i], c.bounds.lower[i] + h, c.bounds.upper[i] - h);
        auto central = [&](double step) {
            Vec yp = x, ym = x;
            yp[i] = centre + step;
            ym[i] = centre - step;
            return (engine::evaluate(c, yp, value_only).evaluation.J - engine::evaluate(c, ym, value_only).evaluation.J) / (2 * step);
        };
        constexpr int kRows = 12;
        constexpr double kShrink = 1.4, kShrink2 = kShrink * kShrink;
        double tableau[kRows][kRows];
        double fd = 0.0, uncertainty = std::numeric_limits<double>::infinity();
        tableau[0][0] = central(h);
        for (int r = 1; r < kRows; ++r) {
            h /= kShrink;
            tableau[0][r] = central(h);
            double factor = kShrink2;
            for (int k = 1; k <= r; ++k) {
                tableau[k][r] = (tableau[k - 1][r] * factor - tableau[k - 1][r - 1]) / (factor - 1.0);
                factor *= kShrink2;
                const double err = std::max(std::abs(tableau[k][r] - tableau[k - 1][r]), std::abs(tableau[k][r] - tableau[k - 1][r - 1]));
                if (err <= uncertainty) {
                    uncertainty = err;
                    fd = tableau[k][r];
                }
            }
        }
        if (centre != x[i]) {
            Vec y = x;
            y[i] = centre;
            fd += g[i] - engine::evaluate(c, y, with_gradient).evaluation.gradient[i];
        }
        const double abs_err = std::abs(g[i] - fd);
        // Relative to the component, with a floor at 1e-9 of the gradient's size so a component that
        // is zero by symmetry does not divide by zero.
        const double rel_err = abs_err / std::max({std::abs(g[i]), std::abs(fd), 1e-9 * g.cwiseAbs().maxCoeff(), 1e-300});
        worst = std::max(worst, rel_err);
        rows.push_back({{"variable", c.variables[i]}, {"analytic", g[i]}, {"fd", fd}, {"fd_uncertainty", uncertainty}, {"abs_error", abs_err}, {"rel_error", rel_err}});
        if (!opt.json) fmt::print("{:<12} {:>18.10g} {:>18.10g} {:>12.3e} {:>12.3e} {:>12.3e}\n", c.variables[i], g[i], fd, uncertainty, abs_err, rel_err);
    }
    // Pass/fail is norm-wise, max_i |a_i - fd_i| / max_i |fd_i|: a component thousands of times
    // smaller than the largest can sit below the finite difference's resolution (the objective's
    // rounding noise over the step), which the per-component errors above then show.
    double max_abs_err = 0.0, max_fd = 0.0;
    for (const auto& row : rows) {
        max_abs_err = std::max(max_abs_err, row["abs_error"].get<double>());
        max_fd = std::max(max_fd, std::abs(row["fd"].get<double>()));
    }
    const double normwise = max_abs_err / std::max(max_fd, 1e-300);
    const bool ok = normwise <= opt.tolerance;
    if (opt.json)
        std::cout << json{{"x", engine::vector_json(x)}, {"J", r.evaluation.J}, {"components", rows}, {"max_rel_error", worst}, {"normwise_rel_error", normwise}, {"tolerance", opt.tolerance}, {"ok", ok}}.dump(2) << "\n";
    else
        fmt::print("max component relative error {:.3e}; norm-wise relative error {:.3e} {} tolerance {:.1e}: {}\n", worst,
                   normwise, ok ? "<=" : ">", opt.tolerance, ok ? "OK" : "FAILED");
    return ok ? 0 : kExitGradient;
}

int cmd_run(const Options& opt) {
    const LoadedCase loaded(opt, true);
    const engine::Case& c = loaded.c;
    // Start point: the config's (or --x), or with --start-search the first feasible candidate.
    const Vec x0 = choose_starts(c, design_point(c, opt), opt.seed, 1, opt.start_search).front();
    const fs::path dir = run_directory(opt);
    std::FILE* progress = opt.json ? stderr : stdout;
    const RecordedRun run = record_run(loaded.config, loaded.host, c, x0, dir, {opt.config, opt.seed}, progress,
                                       opt.start_search > 0 || !opt.x.empty());
    const OptimizationResult& result = run.result.optimization;
    const Evaluation& final_eval = run.result.final_evaluation;
    const json& out = run.result_json;
    const double violation = run.result.max_violation;
    const std::vector<int>& counts0 = run.result.element_counts0;
    const std::vector<int>& counts = run.result.element_counts;
    if (opt.json) {
        std::cout << out.dump(2) << "\n";
    } else {
        fmt::print("\n{}\nx* = {}\nJ* = {:.9g} (from {:.9g}), {} iterations, {} evaluations, {:.3f} s\n", result.stop_reason,
                   join_x(c.variables, result.x), result.J, run.result.J0, result.iterations, result.f_evals, result.wall_s);
        if (c.constraints)
            fmt::print("constraints: max violation {:.3g} ({}); patch element counts {}\n", violation,
                       out["feasible"].get<bool>() ? "feasible" : "INFEASIBLE",
                       counts0 == counts ? "unchanged" : "CHANGED");
        fmt::print("closed loop {} (max Re lambda = {:.6g}); results in {}\n", final_eval.closed_loop_stable ? "stable" : "UNSTABLE",
                   final_eval.stability_margin, dir.string());
        const auto& sc = final_eval.scalars;
        if (sc.count("closed_loop_hinf")) {
            std::string levels;  // the objective's gamma and gamma_min, when it reports them
            for (const char* name : {"gamma", "gamma_min"})
                if (sc.count(name)) levels += fmt::format("{}{} {:.9g}", levels.empty() ? "" : ", ", name, sc.at(name));
            fmt::print("closed-loop H-infinity norm {:.9g}{}\n", sc.at("closed_loop_hinf"),
                       levels.empty() ? "" : " (" + levels + ")");
        }
        // What the objective says its values mean (e.g. that its gamma does not bound this norm).
        for (const std::string& n : final_eval.notes) fmt::print("note: {}\n", n);
    }
    return 0;
}

}  // namespace flexloc::cli
