#include "nlopt_optimizer.hpp"

#include "optimizer_support.hpp"

#include "flexloc/errors.hpp"

#include <fmt/format.h>
#include <nlopt.h>

#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>
#include <map>
#include <memory>

namespace flexloc::optim {

namespace {

const std::map<std::string, nlopt_algorithm>& algorithms() {
    static const std::map<std::string, nlopt_algorithm> table = {
        {"LD_SLSQP", NLOPT_LD_SLSQP}, {"LD_MMA", NLOPT_LD_MMA},     {"LD_CCSAQ", NLOPT_LD_CCSAQ},
        {"LN_COBYLA", NLOPT_LN_COBYLA}, {"GN_ISRES", NLOPT_GN_ISRES}, {"G_MLSL_LDS", NLOPT_G_MLSL_LDS},
        {"LD_LBFGS", NLOPT_LD_LBFGS}, {"LN_BOBYQA", NLOPT_LN_BOBYQA}, {"GN_DIRECT_L", NLOPT_GN_DIRECT_L},
    };
    return table;
}

// State shared with the C callbacks. NLopt's C layer cannot carry C++ exceptions: callbacks
// catch everything, keep the first exception, and force NLopt to stop.
struct Callbacks {
    Problem* problem = nullptr;
    const ConstraintSet* constraints = nullptr;
    Vec x0;
    RunBook* book = nullptr;
    OptimizationResult* result = nullptr;
    nlopt_opt opt = nullptr;
    double tolerance = 1e-8;
    std::exception_ptr failure;
    std::string last_numerical_error;
    int numerical_errors = 0;
    // COBYLA's linear models can break down after J = +inf points and propose a NaN design: the
    // run is stopped there and returns the best feasible point evaluated instead of failing.
    bool nonfinite_proposal = false;
    bool stop_on_nonfinite(unsigned n, const double* xp) {
        if (std::all_of(xp, xp + n, [](double v) { return std::isfinite(v); })) return false;
        nonfinite_proposal = true;
        nlopt_force_stop(opt);
        return true;
    }
    // Best feasible point seen (COBYLA may return a non-best point, SLSQP an infeasible one).
    bool have_best = false;
    Vec best_x;
    double best_J = std::numeric_limits<double>::infinity();
    double scale = 1.0;  // NLopt minimizes scale * J (scale_objective)

    double violation(const Vec& x) const {
        double worst = 0.0;
        const Bounds b = problem->bounds();
        for (int i = 0; i < x.size(); ++i) {
            if (b.lower.size() == x.size()) worst = std::max(worst, b.lower[i] - x[i]);
            if (b.upper.size() == x.size()) worst = std::max(worst, x[i] - b.upper[i]);
        }
        if (constraints) worst = std::max(worst, constraints->values_on_branch(x, x0).maxCoeff());
        return worst;
    }

    double objective(unsigned n, const double* xp, double* grad) {
        if (failure || stop_on_nonfinite(n, xp)) return HUGE_VAL;
        try {
            const Vec x = Eigen::Map<const Vec>(xp, n);
            ObjectiveValue v;
            try {
                v = problem->evaluate(x, grad != nullptr);
            } catch (const NumericalError& e) {
                // No step cut exists in NLopt's interface: a huge value makes the algorithms back
                // off (documented in the README).
                last_numerical_error = e.what();
                ++numerical_errors;
                if (grad) std::fill(grad, grad + n, 0.0);
                return HUGE_VAL;
            }
            if (grad) for (unsigned i = 0; i < n; ++i) grad[i] = scale * v.gradient[i];
            if (std::isfinite(v.J) && v.J < best_J && violation(x) <= tolerance) {
                const Vec previous = have_best ? best_x : x0;
                have_best = true;
                best_J = v.J;
                best_x = x;
                book->record(*result, static_cast<int>(result->history.size()), x, v.J,
                             grad ? v.gradient.norm() : 0.0, (x - previous).norm());
            }
            return scale * v.J;
        } catch (...) {
            failure = std::current_exception();
            nlopt_force_stop(opt);
            return HUGE_VAL;
        }
    }

    void constraint(unsigned m, double* out, unsigned n, const double* xp, double* grad) {
        if (failure || stop_on_nonfinite(n, xp)) {
            std::fill(out, out + m, HUGE_VAL);
            return;
        }
        try {
            const Vec x = Eigen::Map<const Vec>(xp, n);
            const Vec g = constraints->values_on_branch(x, x0);
            for (unsigned j = 0; j < m; ++j) out[j] = g[j];
            if (grad) {
                const Mat jac = constraints->jacobian_on_branch(x, x0);
                for (unsigned j = 0; j < m; ++j)
                    for (unsigned i = 0; i < n; ++i) grad[j * n + i] = jac(j, i);
            }
        } catch (...) {
            failure = std::current_exception();
            nlopt_force_stop(opt);
            std::fill(out, out + m, HUGE_VAL);
        }
    }
};

double objective_trampoline(unsigned n, const double* x, double* grad, void* data) {
    return static_cast<Callbacks*>(data)->objective(n, x, grad);
}
void constraint_trampoline(unsigned m, double* result, unsigned n, const double* x, double* grad, void* data) {
    static_cast<Callbacks*>(data)->constraint(m, result, n, x, grad);
}

using OptPtr = std::unique_ptr<std::remove_pointer_t<nlopt_opt>, decltype(&nlopt_destroy)>;

}  // namespace

Options<NloptOptions> nlopt_options() {
    using O = NloptOptions;
    Options<O> o;
    o.string("algorithm", &O::algorithm, "NLopt algorithm (LD_* gradient-based, LN_* derivative-free, G* global)")
        .one_of({"LD_SLSQP", "LD_MMA", "LD_CCSAQ", "LN_COBYLA", "GN_ISRES", "G_MLSL_LDS", "GN_DIRECT_L"});
    o.string("local_algorithm", &O::local_algorithm, "local optimizer of G_MLSL_LDS")
        .one_of({"LD_MMA", "LD_SLSQP", "LD_CCSAQ", "LD_LBFGS", "LN_COBYLA", "LN_BOBYQA"});
    o.real("xtol_rel", &O::xtol_rel, "", "stop on relative change of x").above(0.0);
    o.real("ftol_rel", &O::ftol_rel, "", "stop on relative change of J").above(0.0);
    // NLopt 2.7's SLSQP stops on absolute accuracy tests (NLOPT_ROUNDOFF_LIMITED 10 % above the
    // optimum of beam_pzt_6_3, J ~ 2e4); CCSAQ with a scaled J stalled at the start of a unit test
    // (test_compare_on_patches), so "auto" scales for LD_SLSQP only.
    o.string("scale_objective", &O::scale_objective, "NLopt minimizes J / |J(x0)|: yes, no, auto (LD_SLSQP only)")
        .one_of({"auto", "yes", "no"});
    o.integer("max_evaluations", &O::max_evaluations, "objective evaluation budget").at_least(1);
    o.real("constraint_tolerance", &O::constraint_tolerance, "constraint unit",
           "NLopt constraint tolerance and the final feasibility check")
        .above(0.0);
    o.integer("seed", &O::seed, "random seed of the global algorithms").at_least(0);
    o.integer("population", &O::population, "GN_ISRES/MLSL population, 0: NLopt default").at_least(0);
    return o;
}

std::string nlopt_result_text(int result) {
    const char* text = nlopt_result_to_string(static_cast<nlopt_result>(result));
    return text ? fmt::format("NLOPT_{}", text) : fmt::format("unknown NLopt result {}", result);
}

NloptOptimizer::NloptOptimizer(NloptOptions options) : options_(std::move(options)) {
    if (!algorithms().count(options_.algorithm))
        throw Error(fmt::format("nlopt: unknown algorithm '{}'", options_.algorithm));
    if (!algorithms().count(options_.local_algorithm))
        throw Error(fmt::format("nlopt: unknown local algorithm '{}'", options_.local_algorithm));
}

OptimizationResult NloptOptimizer::minimize(Problem& problem, const Vec& x0) {
    const std::string who = "nlopt:" + options_.algorithm;
    RunBook book(problem);
    OptimizationResult result;
    const ConstraintSet* constraints = check_start(problem, x0, who);
    const int n = problem.dimension();
    const Bounds box = problem.bounds();
    const bool global = options_.algorithm[0] == 'G';
    if (global && !(box.lower.allFinite() && box.upper.allFinite()))
        throw Error(fmt::format("{}: global algorithms need finite bounds on every design variable", who));
    // DIRECT-L divides the box into hyper-rectangles; NLopt offers it for bound constraints only.
    if (options_.algorithm == "GN_DIRECT_L" && constraints)
        throw Error(fmt::format("{}: DIRECT-L handles the bounds only, and this case has {} constraint rows (use "
                                "GN_ISRES or G_MLSL_LDS for cases with [[constraints]])",
                                who, constraints->size()));

    // Start point evaluated here: a NumericalError there propagates.
    const ObjectiveValue start = problem.evaluate(x0, true);
    book.record(result, 0, x0, start.J, start.gradient.norm(), 0.0);

    Callbacks cb;
    cb.problem = &problem;
    cb.constraints = constraints;
    cb.x0 = x0;
    cb.book = &book;
    cb.result = &result;
    cb.tolerance = options_.constraint_tolerance;
    const bool scale = options_.scale_objective == "yes" || (options_.scale_objective == "auto" && options_.algorithm == "LD_SLSQP");
    if (scale && std::isfinite(start.J) && start.J != 0.0) cb.scale = 1.0 / std::abs(start.J);
    if (std::isfinite(start.J) && cb.violation(x0) <= cb.tolerance) {
        cb.have_best = true;
        cb.best_J = start.J;
        cb.best_x = x0;
    }

    // MLSL has no constraints of its own: with constraints it runs inside AUGLAG.
    const bool mlsl = options_.algorithm == "G_MLSL_LDS";
    const bool wrap = mlsl && constraints;
    OptPtr main(nlopt_create(wrap ? NLOPT_AUGLAG : algorithms().at(options_.algorithm), n), &nlopt_destroy);
    OptPtr mlsl_opt(nullptr, &nlopt_destroy);
    OptPtr local(nullptr, &nlopt_destroy);
    if (!main) throw Error(fmt::format("{}: nlopt_create failed", who));
    cb.opt = main.get();
    nlopt_srand(static_cast<unsigned long>(options_.seed));  // deterministic for a given seed

    auto check = [&](nlopt_result r, const char* what) {
        if (r < 0) throw Error(fmt::format("{}: {} failed: {}", who, what, nlopt_result_text(r)));
    };
    auto configure_stops = [&](nlopt_opt o) {
        check(nlopt_set_xtol_rel(o, options_.xtol_rel), "set_xtol_rel");
        check(nlopt_set_ftol_rel(o, options_.ftol_rel), "set_ftol_rel");
    };
    if (box.lower.size() == n) check(nlopt_set_lower_bounds(main.get(), box.lower.data()), "set_lower_bounds");
    if (box.upper.size() == n) check(nlopt_set_upper_bounds(main.get(), box.upper.data()), "set_upper_bounds");
    check(nlopt_set_min_objective(main.get(), objective_trampoline, &cb), "set_min_objective");
    configure_stops(main.get());
    check(nlopt_set_maxeval(main.get(), options_.max_evaluations), "set_maxeval");
    if (options_.population > 0) check(nlopt_set_population(main.get(), options_.population), "set_population");
    if (constraints) {
        std::vector<double> tol(constraints->size(), options_.constraint_tolerance);
        check(nlopt_add_inequality_mconstraint(main.get(), constraints->size(), constraint_trampoline, &cb, tol.data()),
              "add_inequality_mconstraint");
    }
    if (mlsl) {
        local.reset(nlopt_create(algorithms().at(options_.local_algorithm), n));
        configure_stops(local.get());
        if (wrap) {
            mlsl_opt.reset(nlopt_create(NLOPT_G_MLSL_LDS, n));
            configure_stops(mlsl_opt.get());
            check(nlopt_set_maxeval(mlsl_opt.get(), options_.max_evaluations), "set_maxeval");
            if (options_.population > 0) check(nlopt_set_population(mlsl_opt.get(), options_.population), "set_population");
            check(nlopt_set_local_optimizer(mlsl_opt.get(), local.get()), "set_local_optimizer");
            check(nlopt_set_local_optimizer(main.get(), mlsl_opt.get()), "set_local_optimizer");
        } else {
            check(nlopt_set_local_optimizer(main.get(), local.get()), "set_local_optimizer");
        }
    }

    std::vector<double> x(x0.data(), x0.data() + n);
    double J = cb.scale * start.J;
    const nlopt_result rc = nlopt_optimize(main.get(), x.data(), &J);
    if (cb.failure) std::rethrow_exception(cb.failure);
    J /= cb.scale;

    Vec x_end = Eigen::Map<const Vec>(x.data(), n);
    std::string reason = fmt::format("NLopt {}: {} ({})", options_.algorithm, nlopt_result_text(rc), static_cast<int>(rc));
    if (cb.numerical_errors > 0)
        reason += fmt::format("; {} trial points could not be evaluated and got J = +inf (last: {})",
                              cb.numerical_errors, cb.last_numerical_error);
    if (cb.nonfinite_proposal) {
        reason += "; it proposed a non-finite design (its models broke down after points that could not be "
                  "evaluated) and was stopped";
        if (!x_end.allFinite() || !std::isfinite(J)) {
            x_end = cb.have_best ? cb.best_x : x0;
            J = cb.have_best ? cb.best_J : start.J;
        }
    }
    // NLopt 2.7's SLSQP can return an infeasible point and COBYLA a non-best one: the answer is the
    // best feasible point evaluated.
    const double end_violation = cb.violation(x_end);
    if (end_violation > cb.tolerance || !std::isfinite(J) || (cb.have_best && cb.best_J < J)) {
        if (cb.have_best) {
            reason += fmt::format("; returned point {} (J = {:.10g}, violation {:.3g}) replaced by the best feasible "
                                  "point evaluated",
                                  format_vector(x_end), J, end_violation);
            x_end = cb.best_x;
            J = cb.best_J;
        } else {
            reason += fmt::format("; no feasible point found (violation {:.3g})", end_violation);
        }
    }
    bool ok = rc > 0 && rc != NLOPT_MAXEVAL_REACHED && rc != NLOPT_MAXTIME_REACHED;
    if (global) ok = rc > 0;  // global methods stop on their evaluation budget by design
    finish_smooth_run(book, result, problem, x0, x_end, J, reason, ok, cb.tolerance);
    return result;
}

}  // namespace flexloc::optim
