// flexloc engine library: the host's wiring of one case: config -> structure -> weights ->
// generalized plant -> (block diagonalization) -> controller objective, and the Problem an
// optimizer sees. optimize() (flexloc/engine/run.hpp) runs an optimizer on a Case.
//
// Thread-safety: a Case holds plugin objects, which need not be thread-safe: use one Case per
// thread (load_case again; it is cheap next to an optimization). Distinct Cases may be loaded
// and evaluated on several threads at once, from one shared PluginHost and Config.
// Errors: load_case throws ConfigError (file, line, key, fix) or PluginError; evaluate throws
// Error for a point outside the bounds and NumericalError naming the failing condition.
#pragma once

#include "flexloc/engine/config.hpp"
#include "flexloc/engine/plugin_host.hpp"

#include "flexloc/controller.hpp"
#include "flexloc/optimizer.hpp"
#include "flexloc/structure.hpp"
#include "flexloc/weighting.hpp"

#include <functional>
#include <memory>
#include <string>

namespace flexloc::engine {

/// One case, wired from a config: the plugins are created and the start point is checked.
struct Case {
    std::string structure_plugin, controller_plugin, optimizer_plugin;
    std::string weighting_plugin;  ///< [weights] plugin, default "transfer_function"
    StructureSetup setup;
    std::shared_ptr<StructureModel> structure;
    std::shared_ptr<ControllerObjective> controller;
    /// The signal weights (Sec. 2.5) from the weighting plugin; weighting->signal_weights() gives
    /// the SISO weight of each channel.
    std::shared_ptr<const Weighting> weighting;
    ParameterSet optimizer_parameters;
    std::vector<std::string> variables;
    Bounds bounds;
    Vec x0;
    /// The [[constraints]] entries stacked in one set (ConstraintUnion); nullptr when there are none.
    std::shared_ptr<const ConstraintSet> constraints;
    std::vector<std::string> constraint_plugins;  ///< plugin of each [[constraints]] entry, in order
    /// Every section as validated, defaults filled in, in config order (structure, actuator[i],
    /// disturbance[i], weights, constraints[i], controller, optimizer): the resolved config that
    /// result files record (provenance_json). A disturbance entry appears twice when the weighting
    /// plugin has keys there: its structure keys, then the weighting's (e.g. `weight`).
    std::vector<ParameterSet> sections;

    /// Parses "v1,v2,..." into a design vector of the right size (Error naming the problem).
    Vec parse_design(const std::string& text) const;
};

/// Builds a case; every config problem is a ConfigError naming file, line and key.
Case load_case(const Config& config, const PluginHost& host, bool need_optimizer = false);

/// A run ends feasible when its max_violation is at most this (constraint units, metres for the
/// Sec. 3.4 sets): the smooth optimizers' constraint tolerance (1e-8 by default).
inline constexpr double kFeasibilityTolerance = 1e-8;

/// Largest constraint violation at x: max(0, max_j g_j(x)) over the case's constraints with
/// branches chosen at x (the thesis' rule, Sec. 3.4), and over the bounds.
double max_violation(const Case& c, const Vec& x);

/// The case's constraints violated at x (g_j(x) > 0, branches chosen at x), one "name (g = value)"
/// each; empty when x is feasible or there are no constraints.
std::vector<std::string> violated_constraints(const Case& c, const Vec& x);

/// Throws Error naming every constraint x violates with its value (and how to fix it): a start
/// point must be feasible (Sec. 3.5 step 2). `what` names the point, e.g. "start point".
void require_feasible(const Case& c, const Vec& x, const std::string& what);

/// Everything one evaluation produced.
struct PipelineResult {
    ModalPlant modal;
    GeneralizedPlant plant;  ///< as the controller saw it (block-diagonalized when asked)
    Evaluation evaluation;
};

/// One evaluation at x. Checks x against the bounds and what the structure and controller
/// plugins return against the SDK contract (plugin_contract.hpp); throws NumericalError/Error with
/// the failing condition.
PipelineResult evaluate(const Case& c, const Vec& x, const EvaluationRequest& request);

/// The Problem the optimizers minimize: counts evaluations and forwards accepted iterates.
class CaseProblem final : public Problem {
public:
    using Reporter = std::function<void(const IterationRecord&)>;
    CaseProblem(const Case& c, Reporter reporter) : case_(c), reporter_(std::move(reporter)) {}

    int dimension() const override { return static_cast<int>(case_.x0.size()); }
    Bounds bounds() const override { return case_.bounds; }
    std::vector<std::string> variable_names() const override { return case_.variables; }
    const ConstraintSet* constraints() const override { return case_.constraints.get(); }
    ObjectiveValue evaluate(const Vec& x, bool gradient) override;
    void report(const IterationRecord& record) override;
    int f_evals() const override { return f_evals_; }
    int g_evals() const override { return g_evals_; }

private:
    const Case& case_;
    Reporter reporter_;
    int f_evals_ = 0, g_evals_ = 0;
};

}  // namespace flexloc::engine
