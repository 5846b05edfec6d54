// The host's wiring of one case: config -> structure -> weights -> generalized plant ->
// (block diagonalization) -> controller objective, and the Problem an optimizer sees.
#pragma once

#include "engine/config.hpp"
#include "engine/plugin_host.hpp"

#include "flexloc/controller.hpp"
#include "flexloc/optimizer.hpp"
#include "flexloc/structure.hpp"
#include "flexloc/weights.hpp"

#include <functional>
#include <memory>
#include <string>

namespace flexloc::engine {

/// The config's top-level layout.
inline const std::vector<std::string> kTables = {"structure", "weights", "controller", "optimizer", "case"};
inline const std::vector<std::string> kArrays = {"actuator", "disturbance", "constraints"};

/// Keys of [weights] and the per-disturbance `weight` (Sec. 2.5, Table 6.2).
std::vector<ParameterSpec> weight_specs();
ParameterSpec disturbance_weight_spec();

/// One case, wired from a config: the plugins are created and the start point is checked.
struct Case {
    std::string structure_plugin, controller_plugin, optimizer_plugin;
    StructureSetup setup;
    std::shared_ptr<StructureModel> structure;
    std::shared_ptr<ControllerObjective> controller;
    SignalWeights weights;
    std::shared_ptr<TransferFunctionWeighting> weighting;
    ParameterSet optimizer_parameters;
    std::vector<std::string> variables;
    Bounds bounds;
    Vec x0;

    /// Parses "v1,v2,..." into a design vector of the right size (Error naming the problem).
    Vec parse_design(const std::string& text) const;
};

/// Builds a case; every config problem is a ConfigError naming file, line and key.
Case load_case(const Config& config, const PluginHost& host, bool need_optimizer = false);

/// Everything one evaluation produced.
struct PipelineResult {
    ModalPlant modal;
    GeneralizedPlant plant;  ///< as the controller saw it (block-diagonalized when asked)
    Evaluation evaluation;
};

/// One evaluation at x. Checks x against the bounds; throws NumericalError/Error with the
/// failing condition.
PipelineResult evaluate(const Case& c, const Vec& x, const EvaluationRequest& request);

/// The Problem the optimizers minimize: counts evaluations and forwards accepted iterates.
class CaseProblem final : public Problem {
public:
    using Reporter = std::function<void(const IterationRecord&)>;
    CaseProblem(const Case& c, Reporter reporter) : case_(c), reporter_(std::move(reporter)) {}

    int dimension() const override { return static_cast<int>(case_.x0.size()); }
    Bounds bounds() const override { return case_.bounds; }
    std::vector<std::string> variable_names() const override { return case_.variables; }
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
