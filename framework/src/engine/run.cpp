#include "flexloc/engine/run.hpp"

#include "flexloc/errors.hpp"

#include <fmt/format.h>

#include <chrono>

namespace flexloc::engine {

using nlohmann::json;

std::shared_ptr<Optimizer> create_optimizer(const Case& c, const PluginHost& host) {
    if (c.optimizer_plugin.empty())
        throw Error("the case was loaded without an optimizer (load it with need_optimizer = true)");
    return host.create_optimizer(c.optimizer_plugin, c.optimizer_parameters);
}

RunResult optimize(const Case& c, Optimizer& optimizer, const OptimizeOptions& options) {
    RunResult r;
    r.x0 = options.x0.size() == 0 ? c.x0 : options.x0;
    require_feasible(c, r.x0, "start point");
    // The start point first: a config error or an unstable start is reported before any iteration.
    EvaluationRequest start_request;
    start_request.gradient = false;
    r.J0 = evaluate(c, r.x0, start_request).evaluation.J;
    if (options.on_start) options.on_start(r.J0);

    CaseProblem problem(c, [&](const IterationRecord& record) {
        r.history.push_back(record);
        if (options.on_iteration) options.on_iteration(record);
    });
    const auto t0 = std::chrono::steady_clock::now();
    r.optimization = optimizer.minimize(problem, r.x0);
    r.optimization.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

    EvaluationRequest final_request;
    final_request.report = true;
    r.final_evaluation = evaluate(c, r.optimization.x, final_request).evaluation;
    r.max_violation = max_violation(c, r.optimization.x);
    r.feasible = r.max_violation <= kFeasibilityTolerance;
    r.violated_constraints = violated_constraints(c, r.optimization.x);
    if (c.constraints) {
        r.element_counts0 = c.constraints->element_counts(r.x0);
        r.element_counts = c.constraints->element_counts(r.optimization.x);
    }
    return r;
}

std::string history_header(const Case& c) {
    std::string header = "iteration";
    for (const std::string& v : c.variables) header += "," + v;
    return header + ",J,gradient_norm,step,f_evals,g_evals";
}

std::string history_row(const IterationRecord& rec) {
    std::string row = fmt::format("{}", rec.iteration);
    for (int i = 0; i < rec.x.size(); ++i) row += fmt::format(",{:.17g}", rec.x[i]);
    return row + fmt::format(",{:.17g},{:.17g},{:.17g},{},{}", rec.J, rec.gradient_norm, rec.step, rec.f_evals, rec.g_evals);
}

json vector_json(const Vec& v) { return std::vector<double>(v.data(), v.data() + v.size()); }

json result_json(const Case& c, const RunResult& r) {
    const OptimizationResult& o = r.optimization;
    const Evaluation& ev = r.final_evaluation;
    json out{{"structure", c.structure_plugin}, {"weighting", c.weighting_plugin}, {"controller", c.controller_plugin},
             {"optimizer", c.optimizer_plugin},
             {"variables", c.variables}, {"x0", vector_json(r.x0)}, {"J0", r.J0}, {"x", vector_json(o.x)}, {"J", o.J},
             {"iterations", o.iterations}, {"evaluations", o.f_evals}, {"f_evals", o.f_evals}, {"g_evals", o.g_evals},
             {"wall_s", o.wall_s}, {"stop_reason", o.stop_reason}, {"converged", o.converged},
             {"closed_loop_stable", ev.closed_loop_stable}, {"stability_margin", ev.stability_margin},
             {"gradient", vector_json(ev.gradient)}, {"notes", ev.notes}};
    for (const auto& [k, v] : ev.scalars) out[k] = v;
    out["max_violation"] = r.max_violation;
    out["feasible"] = r.feasible;
    out["violated_constraints"] = r.violated_constraints;
    out["element_counts0"] = r.element_counts0;
    out["element_counts"] = r.element_counts;
    out["element_counts_unchanged"] = r.element_counts0 == r.element_counts;
    return out;
}

}  // namespace flexloc::engine
