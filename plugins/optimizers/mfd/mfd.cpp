#include "mfd.hpp"

#include "optimizer_support.hpp"

#include "flexloc/errors.hpp"

#include <fmt/format.h>
#include <glpk.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

namespace flexloc::optim {

Options<MfdOptions> mfd_options() {
    using O = MfdOptions;
    Options<O> o;
    add_line_search_options(o);
    o.real("eps_z", &O::eps_z, "constraint unit", "constraint j is active when g_j > -eps_z").above(0.0);
    o.real("theta", &O::theta, "", "push-off factor theta_j of every constraint in the LP").at_least(0.0);
    o.real("eps1", &O::eps1, "", "stop when the LP optimum alpha* <= eps1 (unit-length gradients)").above(0.0);
    o.real("eps2", &O::eps2, "", "stop when |f_{k+1} - f_k| / |f_k| <= eps2 and the step <= eps3").above(0.0);
    o.real("eps3", &O::eps3, "bound scale", "step-length part of the eps2 stop").above(0.0);
    o.real("min_step", &O::min_step, "bound scale", "stop when the accepted step size t <= min_step").above(0.0);
    o.boolean("keep_element_counts", &O::keep_element_counts,
              "reject steps that change the finite-element count of a patch (Sec. 3.5 step 6)");
    return o;
}

DirectionLp solve_direction_lp(const Vec& grad_f, const Mat& active_gradients, const Vec& theta) {
    const int n = static_cast<int>(grad_f.size());
    const int p = static_cast<int>(active_gradients.rows());
    if (active_gradients.cols() != n || theta.size() != p)
        throw Error("mfd: direction LP got gradients of inconsistent sizes");
    const double f_norm = grad_f.norm();
    if (!(f_norm > 0) || !std::isfinite(f_norm)) return DirectionLp{0.0, Vec::Zero(n)};

    std::unique_ptr<glp_prob, decltype(&glp_delete_prob)> lp(glp_create_prob(), &glp_delete_prob);
    glp_set_obj_dir(lp.get(), GLP_MAX);
    // Columns 1..n: s_i in [-1, 1]; column n+1: alpha >= 0.
    glp_add_cols(lp.get(), n + 1);
    for (int i = 1; i <= n; ++i) glp_set_col_bnds(lp.get(), i, GLP_DB, -1.0, 1.0);
    glp_set_col_bnds(lp.get(), n + 1, GLP_LO, 0.0, 0.0);
    glp_set_obj_coef(lp.get(), n + 1, 1.0);
    // Rows 1..p: active constraints; row p+1: the objective.
    glp_add_rows(lp.get(), p + 1);
    std::vector<int> ia{0}, ja{0};
    std::vector<double> ar{0.0};
    auto add_row = [&](int row, const Vec& gradient, double weight) {
        const double norm = gradient.norm();
        for (int i = 0; i < n; ++i) {
            if (gradient[i] == 0.0) continue;
            ia.push_back(row);
            ja.push_back(i + 1);
            ar.push_back(gradient[i] / norm);
        }
        if (weight != 0.0) {
            ia.push_back(row);
            ja.push_back(n + 1);
            ar.push_back(weight);
        }
        glp_set_row_bnds(lp.get(), row, GLP_UP, 0.0, 0.0);
    };
    for (int j = 0; j < p; ++j) {
        const Vec gj = active_gradients.row(j).transpose();
        if (!(gj.norm() > 0)) {
            glp_set_row_bnds(lp.get(), j + 1, GLP_FR, 0.0, 0.0);  // a constant constraint: no row
            continue;
        }
        add_row(j + 1, gj, theta[j]);
    }
    add_row(p + 1, grad_f, 1.0);
    glp_load_matrix(lp.get(), static_cast<int>(ia.size()) - 1, ia.data(), ja.data(), ar.data());

    glp_smcp parm;
    glp_init_smcp(&parm);
    parm.msg_lev = GLP_MSG_OFF;
    const int rc = glp_simplex(lp.get(), &parm);
    const int status = glp_get_status(lp.get());
    if (rc != 0 || status != GLP_OPT)
        throw NumericalError("mfd_lp_failed",
                             fmt::format("mfd: GLPK simplex failed on the direction-finding LP (return code {}, "
                                         "status {})",
                                         rc, status));
    DirectionLp out;
    out.s.resize(n);
    for (int i = 0; i < n; ++i) out.s[i] = glp_get_col_prim(lp.get(), i + 1);
    out.alpha = glp_get_col_prim(lp.get(), n + 1);
    return out;
}

Mfd::Mfd(MfdOptions options) : options_(options) {}

OptimizationResult Mfd::minimize(Problem& problem, const Vec& x0) {
    const std::string who = "mfd";
    RunBook book(problem);
    OptimizationResult result;
    const ConstraintSet* constraints = check_start(problem, x0, who);  // step 2

    const int n = problem.dimension();
    const Bounds box = problem.bounds();
    const double scale = bound_scale(box, n);
    const double inf = std::numeric_limits<double>::infinity();
    const Vec lower = box.lower.size() == n ? box.lower : Vec::Constant(n, -inf);
    const Vec upper = box.upper.size() == n ? box.upper : Vec::Constant(n, inf);
    const double t0 = options_.initial_step * scale;
    const double step_stop = options_.eps3 * scale;
    const double t_min = options_.min_step * scale;
    const std::vector<int> counts0 =
        constraints && options_.keep_element_counts ? constraints->element_counts(x0) : std::vector<int>{};

    Vec x = x0;
    ObjectiveValue current = problem.evaluate(x, true);  // a NumericalError here propagates
    if (!std::isfinite(current.J) || current.gradient.size() != n || !current.gradient.allFinite())
        throw NumericalError("non_finite_objective",
                             fmt::format("mfd: J or its gradient is not finite at the start point {}", format_vector(x)));
    book.record(result, 0, x, current.J, current.gradient.norm(), 0.0);

    const std::string element_count_change = "a patch's finite-element count would change";
    auto feasible = [&](const Vec& y, std::string& why) {
        for (int i = 0; i < n; ++i)
            if (y[i] < lower[i] || y[i] > upper[i]) {
                why = fmt::format("bound on {} violated", problem.variable_names()[i]);
                return false;
            }
        if (!constraints) return true;
        const Vec g = constraints->values(y);  // branches chosen at the trial point (thesis)
        int worst = 0;
        g.maxCoeff(&worst);
        if (g[worst] > 0.0) {
            why = fmt::format("constraint '{}' violated (g = {:.3g})", constraints->names()[worst], g[worst]);
            return false;
        }
        if (!counts0.empty() && constraints->element_counts(y) != counts0) {
            why = element_count_change;
            return false;
        }
        return true;
    };

    for (int k = 1; k <= options_.max_iterations; ++k) {
        // Step 4: active constraints (general ones and the box bounds), g_j > -eps_z.
        std::vector<Vec> active_gradients;
        std::vector<std::string> active_names;
        if (constraints) {
            const Vec g = constraints->values(x);
            const Mat jac = constraints->jacobian(x);
            const auto names = constraints->names();
            for (int j = 0; j < g.size(); ++j)
                if (g[j] > -options_.eps_z && jac.row(j).norm() > 0) {
                    active_gradients.push_back(jac.row(j).transpose());
                    active_names.push_back(names[j]);
                }
        }
        for (int i = 0; i < n; ++i) {
            if (x[i] - lower[i] < options_.eps_z) {
                active_gradients.push_back(-Vec::Unit(n, i));
                active_names.push_back(problem.variable_names()[i] + " lower bound");
            }
            if (upper[i] - x[i] < options_.eps_z) {
                active_gradients.push_back(Vec::Unit(n, i));
                active_names.push_back(problem.variable_names()[i] + " upper bound");
            }
        }

        Vec s;
        double alpha_star = inf;
        if (active_gradients.empty()) {
            const double gnorm = current.gradient.norm();
            if (gnorm == 0.0) {
                book.finish(result, x, current.J, k - 1, "gradient is zero at an interior point", true);
                return result;
            }
            s = -current.gradient / gnorm;
        } else {
            // Step 5a: the direction-finding LP.
            Mat G(static_cast<int>(active_gradients.size()), n);
            for (int j = 0; j < G.rows(); ++j) G.row(j) = active_gradients[j].transpose();
            const DirectionLp lp = solve_direction_lp(current.gradient, G, Vec::Constant(G.rows(), options_.theta));
            alpha_star = lp.alpha;
            // Step 5b.
            if (alpha_star <= options_.eps1) {
                std::string names;
                for (const auto& a : active_names) names += (names.empty() ? "" : ", ") + a;
                book.finish(result, x, current.J, k - 1,
                            fmt::format("alpha* = {:.3g} <= eps1 = {:.3g}: no usable feasible direction (KKT point; "
                                        "active: {})",
                                        alpha_star, options_.eps1, names),
                            true);
                return result;
            }
            s = lp.s;
        }
        const double slope = current.gradient.dot(s);

        // Step 6: modified backtracking — feasible, sufficient decrease, element counts kept.
        double t_bound = inf;
        for (int i = 0; i < n; ++i) {
            if (s[i] > 0) t_bound = std::min(t_bound, (upper[i] - x[i]) / s[i]);
            if (s[i] < 0) t_bound = std::min(t_bound, (lower[i] - x[i]) / s[i]);
        }
        double t = std::min(t0, t_bound);
        bool accepted = false;
        std::string last_rejection;
        Vec x_trial;
        ObjectiveValue trial;
        // Steps at which a foreign mesh line lands on a patch node (Figs. 3.6-3.7); tried when a
        // shorter step is needed because an element count would change.
        std::vector<double> aligned;
        auto shrink = [&](bool count_changed) {
            if (count_changed && constraints) {
                for (double a : constraints->aligned_steps(x, s, t)) aligned.push_back(a);
                std::sort(aligned.begin(), aligned.end());
            }
            double next = t * options_.beta_hat;
            while (!aligned.empty() && aligned.back() >= t) aligned.pop_back();
            if (!aligned.empty() && aligned.back() > next) {
                next = aligned.back();
                aligned.pop_back();
            }
            t = next;
        };
        while (t > t_min) {
            x_trial = (x + t * s).cwiseMax(lower).cwiseMin(upper);
            std::string why;
            if (!feasible(x_trial, why)) {
                last_rejection = fmt::format("t = {:.3g}: {}", t, why);
                shrink(why == element_count_change);
                continue;
            }
            try {
                trial = problem.evaluate(x_trial, false);
            } catch (const NumericalError& e) {
                last_rejection = fmt::format("t = {:.3g}: cannot evaluate: {}", t, e.what());
                shrink(false);
                continue;
            }
            if (!std::isfinite(trial.J) || trial.J > current.J + options_.alpha_hat * t * slope) {
                last_rejection = fmt::format("t = {:.3g}: insufficient decrease (J = {:.10g})", t, trial.J);
                shrink(false);
                continue;
            }
            try {
                trial = problem.evaluate(x_trial, true);
            } catch (const NumericalError& e) {
                last_rejection = fmt::format("t = {:.3g}: gradient cannot be evaluated: {}", t, e.what());
                shrink(false);
                continue;
            }
            if (trial.gradient.size() != n || !trial.gradient.allFinite()) {
                last_rejection = fmt::format("t = {:.3g}: gradient not finite", t);
                shrink(false);
                continue;
            }
            accepted = true;
            break;
        }
        if (!accepted) {
            // Step 8: the step size became too small. When the last trials only failed the
            // decrease test, no better point exists along s at the min_step resolution.
            const bool stationary = last_rejection.find("insufficient decrease") != std::string::npos;
            book.finish(result, x, current.J, k - 1,
                        fmt::format("step size t <= min_step = {:.3g} without a feasible, better point (last "
                                    "rejection: {}; alpha* = {:.3g})",
                                    t_min, last_rejection, alpha_star),
                        stationary);
            return result;
        }
        const double step = (x_trial - x).norm();
        const double rel_change = std::abs(trial.J - current.J) / std::max(std::abs(current.J), 1e-300);
        x = x_trial;
        current = trial;
        book.record(result, k, x, current.J, current.gradient.norm(), step);
        // Step 7.
        if (rel_change <= options_.eps2 && step <= step_stop) {
            book.finish(result, x, current.J, k,
                        fmt::format("|dJ/J| = {:.3g} <= eps2 = {:.3g} and step {:.3g} <= eps3 = {:.3g}", rel_change,
                                    options_.eps2, step, step_stop),
                        true);
            return result;
        }
    }
    book.finish(result, x, current.J, options_.max_iterations,
                fmt::format("reached max_iterations = {} (last step {:.3g})", options_.max_iterations,
                            result.history.back().step),
                false);
    return result;
}

}  // namespace flexloc::optim
