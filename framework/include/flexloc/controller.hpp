// flexloc SDK: closed-loop criteria (Ch. 4-5). A ControllerObjective designs a controller for the
// generalized plant (or evaluates a controller-free criterion such as MNRD) and returns the
// objective J with its gradient with respect to the design vector.
#pragma once

#include "flexloc/plant.hpp"
#include "flexloc/structure.hpp"

#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace flexloc {

struct EvaluationRequest {
    bool gradient = true;  ///< compute dJ/dx
    bool tables = false;   ///< fill Evaluation::tables (e.g. diagonal Gramians and AREs, Tables 6.3-6.5)
    bool report = false;   ///< costly diagnostics for people (closed-loop H-inf norm...), not for optimizers
};

/// What a controller objective sees: the modal plant and the generalized plant built from it
/// (block-diagonalized when the objective asks for it).
struct EvaluationContext {
    const ModalPlant& modal;
    const GeneralizedPlant& plant;
};

/// A labelled table for people, e.g. the thesis' Tables 6.3-6.5. The host knows nothing about it
/// but its labels: `flexloc eval --tables` prints the title, a header of column labels and one line
/// per row; `--json` exports {"title", "columns", "rows", "values" (one array per row)}.
struct Table {
    std::string title;                 ///< e.g. "Controllability Gramians (Table 6.3)"
    std::vector<std::string> columns;  ///< one label per column, e.g. "(A, B1) exact"
    std::vector<std::string> rows;     ///< one label per row, e.g. state_labels(plant) (plant.hpp)
    Mat values;                        ///< rows.size() x columns.size() (checked by the host)
};
/// A table whose columns are `columns` (label, values), each of rows.size() entries; an entry
/// count that differs is an Error naming the column.
Table column_table(std::string title, std::vector<std::string> rows,
                   const std::vector<std::pair<std::string, Vec>>& columns);

/// The result of one evaluation.
struct Evaluation {
    double J = 0.0;     ///< the objective (closed-loop H2^2 for controllers)
    Vec gradient;       ///< dJ/dx, empty when not requested
    bool closed_loop_stable = false;
    double stability_margin = 0.0;  ///< max Re(lambda(A_c)), negative when stable
    /// Named scalar diagnostics: "gamma_min", "gamma", "closed_loop_hinf", ...
    std::map<std::string, double> scalars;
    /// With request.tables: tables for people by key, the key naming each in `eval --json`
    /// ("tables": {"<key>": ...}) and ordering them in print, e.g. "table_6_3".
    std::map<std::string, Table> tables;
    /// Something is wrong or doubtful (printed as "warning: ...").
    std::vector<std::string> warnings;
    /// Nothing is wrong: what a value means, for people (printed as "note: ..." by eval and run, and
    /// in their JSON "notes"), e.g. that a reported gamma is not a bound on closed_loop_hinf.
    /// Objectives may leave it empty unless request.report.
    std::vector<std::string> notes;
    /// The closed loop, when the objective designs a controller (for simulation and norms).
    std::optional<ClosedLoop> closed_loop;
    /// The controller x_K' = A x_K + B y, u = C x_K + D y (A_K, B_K, C_K, D_K) for the plant the
    /// objective saw, when the objective designs one. The closed loop's last states are x_K or,
    /// for an estimator-form loop (H-inf central controller), the estimation error x - x_K.
    std::optional<StateSpace> controller;
};

class ControllerObjective {
public:
    virtual ~ControllerObjective() = default;
    /// True when evaluate() wants the block-diagonalized plant of Thm 2.6.1.
    virtual bool needs_block_diagonal_plant() const { return true; }
    /// J finite; with request.gradient, one finite dJ/dx_k per design variable (plugin.hpp, "Contract"). Throws
    /// NumericalError naming the failed condition (no stabilizing ARE solution, unstable closed loop, infeasible gamma...).
    virtual Evaluation evaluate(const EvaluationContext& context, const EvaluationRequest& request) const = 0;
    /// What to try when evaluate() finds the closed loop unstable, in this objective's terms (e.g.
    /// "a smaller alpha or a larger beta"): the host appends it, naming the plugin, to a
    /// NumericalError("closed_loop_unstable") thrown by evaluate(). Empty (the default): no hint.
    virtual std::string instability_hint() const { return {}; }
};

}  // namespace flexloc
