#include "optimizer_support.hpp"

#include "flexloc/errors.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace flexloc::optim {

RunBook::RunBook(Problem& problem)
    : problem_(problem), f0_(problem.f_evals()), g0_(problem.g_evals()), start_(std::chrono::steady_clock::now()) {}

int RunBook::f_evals() const { return problem_.f_evals() - f0_; }
int RunBook::g_evals() const { return problem_.g_evals() - g0_; }

double RunBook::elapsed_s() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void RunBook::record(OptimizationResult& result, int iteration, const Vec& x, double J, double gradient_norm,
                     double step) {
    IterationRecord rec;
    rec.iteration = iteration;
    rec.x = x;
    rec.J = J;
    rec.gradient_norm = gradient_norm;
    rec.step = step;
    rec.f_evals = f_evals();
    rec.g_evals = g_evals();
    result.history.push_back(rec);
    problem_.report(rec);
}

void RunBook::finish(OptimizationResult& result, const Vec& x, double J, int iterations, std::string stop_reason,
                     bool converged) const {
    result.x = x;
    result.J = J;
    result.iterations = iterations;
    result.f_evals = f_evals();
    result.g_evals = g_evals();
    result.wall_s = elapsed_s();
    result.stop_reason = std::move(stop_reason);
    result.converged = converged;
}

const ConstraintSet* check_start(const Problem& problem, const Vec& x0, const std::string& who) {
    require_inside_bounds(problem, x0, who);
    const ConstraintSet* constraints = problem.constraints();
    if (constraints && constraints->size() == 0) return nullptr;
    if (constraints) require_feasible_start(problem, x0, 0.0, who);
    return constraints;
}

double bound_scale(const Bounds& bounds, int n) {
    double scale = std::numeric_limits<double>::infinity();
    for (int i = 0; i < n; ++i) {
        if (i >= bounds.lower.size() || i >= bounds.upper.size()) continue;
        const double width = bounds.upper[i] - bounds.lower[i];
        if (std::isfinite(width) && width > 0) scale = std::min(scale, width);
    }
    return std::isfinite(scale) ? scale : 1.0;
}

void require_inside_bounds(const Problem& problem, const Vec& x, const std::string& who) {
    const int n = problem.dimension();
    if (x.size() != n)
        throw Error(fmt::format("{}: start point has {} entries but the problem has {} design variables", who,
                                x.size(), n));
    const Bounds b = problem.bounds();
    const auto names = problem.variable_names();
    for (int i = 0; i < n; ++i) {
        const std::string name = i < static_cast<int>(names.size()) ? names[i] : fmt::format("x[{}]", i);
        if (!std::isfinite(x[i]))
            throw Error(fmt::format("{}: start point {} = {} is not a finite number", who, name, x[i]));
        if ((b.lower.size() == n && x[i] < b.lower[i]) || (b.upper.size() == n && x[i] > b.upper[i]))
            throw Error(fmt::format("{}: start point {} = {} lies outside its bounds [{}, {}] (fix: choose a start "
                                    "point inside the bounds)",
                                    who, name, x[i], b.lower[i], b.upper[i]));
    }
}

double max_violation(const Problem& problem, const Vec& x) {
    double worst = 0.0;
    const Bounds b = problem.bounds();
    for (int i = 0; i < x.size(); ++i) {
        if (i < b.lower.size()) worst = std::max(worst, b.lower[i] - x[i]);
        if (i < b.upper.size()) worst = std::max(worst, x[i] - b.upper[i]);
    }
    if (const ConstraintSet* c = problem.constraints(); c && c->size() > 0) {
        const Vec g = c->values(x);
        for (int j = 0; j < g.size(); ++j) worst = std::max(worst, g[j]);
    }
    return worst;
}

void require_feasible_start(const Problem& problem, const Vec& x, double tolerance, const std::string& who) {
    const ConstraintSet* c = problem.constraints();
    if (!c || c->size() == 0) return;
    const Vec g = c->values(x);
    const auto names = c->names();
    std::string violated;
    for (int j = 0; j < g.size(); ++j)
        if (!(g[j] <= tolerance))
            violated += fmt::format("{}  {} (g = {:.6g})", violated.empty() ? "" : ";", j < (int)names.size() ? names[j] : fmt::format("g[{}]", j), g[j]);
    if (!violated.empty())
        throw Error(fmt::format("{}: the start point {} violates constraints:{} (fix: choose a feasible start point)",
                                who, format_vector(x), violated));
}

void finish_smooth_run(RunBook& book, OptimizationResult& result, const Problem& problem, const Vec& x0, const Vec& x,
                       double J, std::string reason, bool converged, double tolerance) {
    const double violation = max_violation(problem, x);
    if (violation > tolerance) {
        reason += fmt::format("; final point violates the constraints by {:.3g}", violation);
        converged = false;
    }
    if (const ConstraintSet* constraints = problem.constraints(); constraints && constraints->size() > 0) {
        const auto counts0 = constraints->element_counts(x0);
        if (!counts0.empty() && constraints->element_counts(x) != counts0) {
            reason += "; a patch's finite-element count differs from the start";
            converged = false;
        }
        if (!constraints->describe_branches(x0).empty()) reason += "; conditional constraints kept the start point's branches";
    }
    if (result.history.back().x != x)
        book.record(result, result.history.back().iteration + 1, x, J, 0.0, (x - result.history.back().x).norm());
    book.finish(result, x, J, static_cast<int>(result.history.size()) - 1, std::move(reason), converged);
}

std::string format_vector(const Vec& x) {
    std::string out = "[";
    for (int i = 0; i < x.size(); ++i) out += fmt::format("{}{:.6g}", i ? ", " : "", x[i]);
    return out + "]";
}

}  // namespace flexloc::optim
