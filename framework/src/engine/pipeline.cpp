#include "flexloc/engine/pipeline.hpp"

#include "engine/constraint_union.hpp"
#include "engine/plugin_contract.hpp"
#include "engine/model_limits.hpp"

#include "flexloc/errors.hpp"
#include "flexloc/modal.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cmath>
#include <sstream>

namespace flexloc::engine {

namespace {

std::vector<std::string> names_of(const std::vector<ParameterSpec>& specs) {
    std::vector<std::string> names;
    for (const ParameterSpec& s : specs) names.push_back(s.name);
    return names;
}

// --set pair1.x=0.3: the start of a design variable (Config::design_starts), within its bounds.
void apply_design_starts(const Config& config, Case& c) {
    for (const auto& [name, start] : config.design_starts()) {
        const SourceLocation where{"--set " + start.assignment, 0, 0};
        const auto it = std::find(c.variables.begin(), c.variables.end(), name);
        if (it == c.variables.end()) {
            std::vector<std::string> candidates = c.variables;
            for (const auto* list : {&kTables, &kArrays})
                for (const std::string& section : *list) candidates.push_back(section + "." + name.substr(name.find('.') + 1));
            const std::string close = closest_match(name, candidates);
            throw ConfigError(where, name,
                              fmt::format("'{}' is neither a section of the configuration nor a design variable of "
                                          "structure plugin '{}'",
                                          name.substr(0, name.find('.')), c.structure_plugin),
                              fmt::format("{}design variables: {}; sections: [{}], [[{}]]",
                                          close.empty() ? "" : fmt::format("did you mean {}? ", close),
                                          fmt::join(c.variables, ", "), fmt::join(kTables, "], ["),
                                          fmt::join(kArrays, "]], [[")));
        }
        const auto i = it - c.variables.begin();
        if (!(start.value >= c.bounds.lower[i] && start.value <= c.bounds.upper[i]))
            throw ConfigError(where, name,
                              fmt::format("start {} of {} is outside its bounds [{}, {}]", start.value, name,
                                          c.bounds.lower[i], c.bounds.upper[i]),
                              "give a start inside the bounds (`flexloc info` lists them)");
        c.x0[i] = start.value;
    }
}

// The plugin a section names; an unknown name is a ConfigError at the section's `plugin` key.
const PluginDescriptor& find_for_section(const Config& config, const PluginHost& host, const std::string& section,
                                         const std::string& name, PluginKind kind) {
    try {
        return host.find(name, kind);
    } catch (const PluginError& e) {
        throw config.error(section + ".plugin", e.what(),
                           fmt::format("name a {} plugin listed by `flexloc plugins`", to_string(kind)));
    }
}

}  // namespace

Case load_case(const Config& config, const PluginHost& host, bool need_optimizer) {
    config.check_sections(kTables, kArrays);
    Case c;
    // Structure, its pairs and disturbances.
    c.structure_plugin = config.plugin_name("structure");
    const PluginDescriptor& sd = host.find(c.structure_plugin, PluginKind::structure);
    c.setup.structure = config.parameters("structure", sd.info.parameters);
    c.sections.push_back(c.setup.structure);
    const int npairs = config.array_size("actuator");
    for (int i = 0; i < npairs; ++i) {
        c.setup.pairs.push_back(config.array_entry("actuator", i, sd.info.pair_parameters));
        c.sections.push_back(c.setup.pairs.back());
    }
    // The weighting plugin (Sec. 2.5) and its keys of each [[disturbance]] entry (e.g. `weight`).
    c.weighting_plugin = config.plugin_name("weights", "transfer_function");
    const PluginDescriptor& wd = find_for_section(config, host, "weights", c.weighting_plugin, PluginKind::weighting);
    WeightingSetup weighting;
    const int ndist = config.array_size("disturbance");
    for (int i = 0; i < ndist; ++i) {
        c.setup.disturbances.push_back(config.array_entry("disturbance", i, sd.info.disturbance_parameters,
                                                          names_of(wd.info.disturbance_parameters)));
        c.sections.push_back(c.setup.disturbances.back());
        weighting.disturbances.push_back(config.array_entry("disturbance", i, wd.info.disturbance_parameters,
                                                            names_of(sd.info.disturbance_parameters)));
        if (!wd.info.disturbance_parameters.empty()) c.sections.push_back(weighting.disturbances.back());
    }
    c.structure = in_stage(fmt::format("building the structure model ({})", c.structure_plugin),
                           [&] { return host.create_structure(c.structure_plugin, c.setup); });
    c.variables = c.structure->design_variables();
    c.bounds = c.structure->design_bounds();
    c.x0 = c.structure->initial_design();
    const int design_size = check_design_space(c.structure_plugin, c.variables, c.bounds, c.x0);
    apply_design_starts(config, c);

    // Weights: built once from the modal plant at the start point (channel counts, labels).
    weighting.parameters = config.parameters("weights", wd.info.parameters);
    c.sections.push_back(weighting.parameters);
    weighting.start = in_stage(fmt::format("the modal analysis at the start point ({})", c.structure_plugin),
                               [&] { return c.structure->modal_plant(c.x0, false); });
    check_modal_plant(c.structure_plugin, weighting.start, design_size, false);
    if (weighting.start.disturbance_input.value.cols() != ndist)
        throw Error(fmt::format("structure '{}' reports {} disturbances for {} [[disturbance]] entries",
                                c.structure_plugin, weighting.start.disturbance_input.value.cols(), ndist));
    weighting.config_path = config.path();
    c.weighting = in_stage(fmt::format("building the signal weights ({})", c.weighting_plugin),
                           [&] { return host.create_weighting(c.weighting_plugin, weighting); });
    refuse_oversized_plant(config, c.weighting->signal_weights(), weighting.start, design_size);

    // Constraints: one plugin per [[constraints]] entry, stacked in entry order (Sec. 3.4).
    std::vector<std::shared_ptr<const ConstraintSet>> constraint_sets;
    for (int i = 0; i < config.array_size("constraints"); ++i) {
        const std::string section = fmt::format("constraints[{}]", i + 1);
        const std::string name = config.plugin_name(section);
        const PluginDescriptor& kd = find_for_section(config, host, section, name, PluginKind::constraints);
        ConstraintSetup setup;
        setup.parameters = config.array_entry("constraints", i, kd.info.parameters, {"plugin"});
        c.sections.push_back(setup.parameters);
        setup.variables = c.variables;
        setup.bounds = c.bounds;
        setup.structure = c.setup;
        std::shared_ptr<const ConstraintSet> set = host.create_constraints(name, setup);
        if (set->size() > 0 && set->values(c.x0).size() != set->size())
            throw Error(fmt::format("constraint plugin '{}' ({}) gives {} values for {} constraints", name, section,
                                    set->values(c.x0).size(), set->size()));
        c.constraint_plugins.push_back(name);
        constraint_sets.push_back(std::move(set));
    }
    if (!constraint_sets.empty()) c.constraints = std::make_shared<ConstraintUnion>(std::move(constraint_sets));

    c.controller_plugin = config.plugin_name("controller");
    const PluginDescriptor& cd = host.find(c.controller_plugin, PluginKind::controller);
    c.sections.push_back(config.parameters("controller", cd.info.parameters));
    c.controller = host.create_controller(c.controller_plugin, c.sections.back());

    if (need_optimizer || config.has("optimizer")) {
        c.optimizer_plugin = config.plugin_name("optimizer", "gradient_descent");
        const PluginDescriptor& od = host.find(c.optimizer_plugin, PluginKind::optimizer);
        c.optimizer_parameters = config.parameters("optimizer", od.info.parameters);
        c.sections.push_back(c.optimizer_parameters);
        // Created once here so that the plugin's own checks (e.g. a count beyond int) fail at load.
        (void)host.create_optimizer(c.optimizer_plugin, c.optimizer_parameters);
    }
    return c;
}

Vec Case::parse_design(const std::string& text) const {
    std::vector<double> values;
    std::stringstream ss(text);
    std::string item;
    const std::string expected = fmt::format("give {} comma-separated values: {}", variables.size(), fmt::join(variables, ", "));
    while (std::getline(ss, item, ',')) {
        char* end = nullptr;
        errno = 0;
        const double value = std::strtod(item.c_str(), &end);
        if (end == item.c_str() || item.find_first_not_of(" \t", static_cast<size_t>(end - item.c_str())) != std::string::npos)
            throw UsageError(fmt::format("--x: '{}' is not a number ({})", item, expected));
        if (errno == ERANGE && std::abs(value) > 1.0)
            throw UsageError(fmt::format("--x: '{}' is beyond the range of a double (|x| <= 1.8e308) ({})", item, expected));
        values.push_back(value);  // an underflow to 0 or a subnormal is a number; bounds checks follow
    }
    if (values.size() != variables.size())
        throw UsageError(fmt::format("--x: {} values given, the design vector has {} ({})", values.size(), variables.size(),
                                     fmt::join(variables, ", ")));
    for (size_t i = 0; i < values.size(); ++i) {
        const auto k = static_cast<Eigen::Index>(i);
        if (!(values[i] >= bounds.lower[k] && values[i] <= bounds.upper[k]))
            throw UsageError(fmt::format("--x: {} = {} is outside its bounds [{}, {}]", variables[i], values[i], bounds.lower[k],
                                         bounds.upper[k]));
    }
    return Eigen::Map<Vec>(values.data(), static_cast<Eigen::Index>(values.size()));
}

double max_violation(const Case& c, const Vec& x) {
    double worst = 0.0;
    for (int i = 0; i < x.size(); ++i)
        worst = std::max({worst, c.bounds.lower[i] - x[i], x[i] - c.bounds.upper[i]});
    if (c.constraints && c.constraints->size() > 0) worst = std::max(worst, c.constraints->values(x).maxCoeff());
    return worst;
}

std::vector<std::string> violated_constraints(const Case& c, const Vec& x) {
    std::vector<std::string> out;
    if (!c.constraints || c.constraints->size() == 0) return out;
    const Vec g = c.constraints->values(x);
    const std::vector<std::string> names = c.constraints->names();
    for (int j = 0; j < g.size(); ++j)
        if (!(g[j] <= 0.0)) out.push_back(fmt::format("{} (g = {:.6g})", names[j], g[j]));
    return out;
}

void require_feasible(const Case& c, const Vec& x, const std::string& what) {
    const std::vector<std::string> violated = violated_constraints(c, x);
    if (violated.empty()) return;
    std::vector<std::string> coordinates;
    for (int i = 0; i < x.size(); ++i) coordinates.push_back(fmt::format("{} = {:.6g}", c.variables[i], x[i]));
    throw Error(fmt::format("the {} ({}) violates {} constraint{}:\n  {}\n(fix: move the pairs in the config or "
                            "with --x, or let --start-search N draw a feasible start point)",
                            what, fmt::join(coordinates, ", "), violated.size(), violated.size() == 1 ? "" : "s",
                            fmt::join(violated, "\n  ")));
}

PipelineResult evaluate(const Case& c, const Vec& x, const EvaluationRequest& request) {
    if (x.size() != c.x0.size())
        throw Error(fmt::format("design vector has {} entries, expected {}", x.size(), c.x0.size()));
    for (int i = 0; i < x.size(); ++i) {
        if (!std::isfinite(x[i])) throw Error(fmt::format("design variable {} is not finite", c.variables[i]));
        if (x[i] < c.bounds.lower[i] || x[i] > c.bounds.upper[i])
            throw Error(fmt::format("design variable {} = {} is outside its bounds [{}, {}]", c.variables[i], x[i],
                                    c.bounds.lower[i], c.bounds.upper[i]));
    }
    PipelineResult r;
    const int design_size = static_cast<int>(x.size());
    r.modal = in_stage(fmt::format("the modal analysis ({})", c.structure_plugin), [&] { return c.structure->modal_plant(x, request.gradient); });
    check_modal_plant(c.structure_plugin, r.modal, design_size, request.gradient);
    in_stage(fmt::format("building the generalized plant ({})", c.weighting_plugin), [&] {
        GeneralizedPlant g = c.weighting->generalized_plant(r.modal);
        check_generalized_plant(c.weighting_plugin, g, r.modal, design_size, request.gradient);
        r.plant = c.controller->needs_block_diagonal_plant() ? block_diagonalize(std::move(g)) : std::move(g);
    });
    r.evaluation = in_stage(fmt::format("evaluating the controller ({})", c.controller_plugin), [&] {
        try {
            return c.controller->evaluate(EvaluationContext{r.modal, r.plant}, request);
        } catch (const NumericalError& e) {
            // A failed condition at this x: an optimizer's line search rejects the step. An unstable
            // loop gets the objective's own hint (which of its parameters to change).
            const std::string hint = e.condition() == "closed_loop_unstable" ? c.controller->instability_hint() : "";
            if (hint.empty()) throw;
            throw NumericalError(e.condition(), fmt::format("{}; controller '{}': {}", e.what(), c.controller_plugin, hint));
        } catch (const ConfigError&) {
            throw;
        } catch (const PluginError&) {
            throw;
        } catch (const Error& e) {
            // e.g. close_loop's contract rules: say which plugin broke them.
            throw Error(fmt::format("controller plugin '{}': {}", c.controller_plugin, e.what()));
        }
    });
    check_evaluation(c.controller_plugin, r.evaluation, design_size, request);
    return r;
}

ObjectiveValue CaseProblem::evaluate(const Vec& x, bool gradient) {
    ++f_evals_;
    if (gradient) ++g_evals_;
    EvaluationRequest request;
    request.gradient = gradient;
    const PipelineResult r = engine::evaluate(case_, x, request);
    return {r.evaluation.J, r.evaluation.gradient};
}

void CaseProblem::report(const IterationRecord& record) {
    if (reporter_) reporter_(record);
}

}  // namespace flexloc::engine
