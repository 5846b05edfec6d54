// flexloc SDK: optimizers (Sec. 3.2-3.5) and the problem they minimize.
#pragma once

#include "flexloc/constraints.hpp"
#include "flexloc/types.hpp"

#include <string>
#include <vector>

namespace flexloc {

struct ObjectiveValue {
    double J = 0.0;
    Vec gradient;  ///< empty when not requested
};

/// One line of an optimization history.
struct IterationRecord {
    int iteration = 0;
    Vec x;
    double J = 0.0;
    double gradient_norm = 0.0;
    double step = 0.0;   ///< ||x_k - x_{k-1}||
    int f_evals = 0;     ///< objective evaluations so far
    int g_evals = 0;     ///< gradient evaluations so far
};

struct OptimizationResult {
    Vec x;
    double J = 0.0;
    int iterations = 0;
    int f_evals = 0;
    int g_evals = 0;
    double wall_s = 0.0;
    std::string stop_reason;  ///< e.g. "step length 8.1e-07 < tolerance 1e-06"
    bool converged = false;   ///< stopped on a convergence test (not on an iteration limit/failure)
    std::vector<IterationRecord> history;
};

/// The problem an optimizer sees. Provided by the host; counts evaluations itself.
class Problem {
public:
    virtual ~Problem() = default;
    virtual int dimension() const = 0;
    virtual Bounds bounds() const = 0;
    virtual std::vector<std::string> variable_names() const = 0;
    /// J (and dJ/dx when `gradient`). Throws NumericalError where the design cannot be evaluated
    /// (e.g. unstable closed loop): a line search should treat that as a rejected trial point.
    virtual ObjectiveValue evaluate(const Vec& x, bool gradient) = 0;
    /// Constraints beyond the bounds; nullptr when there are none.
    virtual const ConstraintSet* constraints() const { return nullptr; }
    /// Called once per accepted iterate (progress display, history file).
    virtual void report(const IterationRecord& record) = 0;
    virtual int f_evals() const = 0;
    virtual int g_evals() const = 0;
};

class Optimizer {
public:
    virtual ~Optimizer() = default;
    virtual OptimizationResult minimize(Problem& problem, const Vec& x0) = 0;
    /// How the optimizer treats conditional constraints (Sec. 3.4): true when it keeps the
    /// branches chosen at its start point for the whole run (ConstraintSet::values_on_branch; smooth
    /// methods), false when it re-chooses them at every point (values(x); mfd, as the thesis does).
    /// The host prints the start point's branches in the run log when this is true.
    virtual bool keeps_start_branches() const { return true; }
};

}  // namespace flexloc
