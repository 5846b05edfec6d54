#include "ipopt_optimizer.hpp"

#include "optimizer_support.hpp"

#include "flexloc/errors.hpp"

#include <IpIpoptApplication.hpp>
#include <IpTNLP.hpp>
#include <fmt/format.h>

#include <cmath>
#include <deque>
#include <exception>
#include <limits>
#include <mutex>

namespace flexloc::optim {

namespace {

// The TNLP view of a flexloc Problem. Conditional constraints keep the branches of the start
// point. Exceptions other than NumericalError are caught, kept and re-raised after the solve
// (Ipopt cannot carry C++ exceptions through its Fortran/C layers); a NumericalError at a trial
// point is an evaluation error, which makes Ipopt cut the step back.
class ProblemTnlp : public Ipopt::TNLP {
public:
    ProblemTnlp(Problem& problem, const Vec& x0, RunBook& book, OptimizationResult& result)
        : problem_(problem), x0_(x0), book_(book), result_(result), n_(problem.dimension()) {
        constraints_ = problem.constraints();
        if (constraints_ && constraints_->size() == 0) constraints_ = nullptr;
        m_ = constraints_ ? constraints_->size() : 0;
    }

    double objective_scaling = 1.0;
    std::exception_ptr failure;
    Vec final_x;
    double final_J = 0.0;
    Ipopt::SolverReturn final_status = Ipopt::UNASSIGNED;
    std::string last_numerical_error;

    bool get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac_g, Ipopt::Index& nnz_h_lag,
                      IndexStyleEnum& index_style) override {
        n = n_;
        m = m_;
        nnz_jac_g = n_ * m_;  // dense: every constraint row of Sec. 3.4 may involve any coordinate
        nnz_h_lag = 0;        // limited-memory Hessian
        index_style = C_STYLE;
        return true;
    }

    bool get_bounds_info(Ipopt::Index n, Ipopt::Number* x_l, Ipopt::Number* x_u, Ipopt::Index m, Ipopt::Number* g_l,
                         Ipopt::Number* g_u) override {
        const Bounds b = problem_.bounds();
        for (int i = 0; i < n; ++i) {
            x_l[i] = b.lower.size() == n && std::isfinite(b.lower[i]) ? b.lower[i] : -2e19;
            x_u[i] = b.upper.size() == n && std::isfinite(b.upper[i]) ? b.upper[i] : 2e19;
        }
        for (int j = 0; j < m; ++j) {
            g_l[j] = -2e19;  // below nlp_lower_bound_inf: no lower bound
            g_u[j] = 0.0;
        }
        return true;
    }

    bool get_scaling_parameters(Ipopt::Number& obj_scaling, bool& use_x_scaling, Ipopt::Index, Ipopt::Number*,
                                bool& use_g_scaling, Ipopt::Index, Ipopt::Number*) override {
        obj_scaling = objective_scaling;
        use_x_scaling = false;
        use_g_scaling = false;
        return true;
    }

    bool get_starting_point(Ipopt::Index n, bool init_x, Ipopt::Number* x, bool init_z, Ipopt::Number*,
                            Ipopt::Number*, Ipopt::Index, bool init_lambda, Ipopt::Number*) override {
        if (!init_x || init_z || init_lambda) return false;
        for (int i = 0; i < n; ++i) x[i] = x0_[i];
        return true;
    }

    bool eval_f(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Number& obj_value) override {
        return guarded([&] {
            const Evaluated& e = evaluate(Eigen::Map<const Vec>(x, n), false);
            obj_value = e.J;
        });
    }

    bool eval_grad_f(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Number* grad_f) override {
        return guarded([&] {
            const Evaluated& e = evaluate(Eigen::Map<const Vec>(x, n), true);
            for (int i = 0; i < n; ++i) grad_f[i] = e.gradient[i];
        });
    }

    bool eval_g(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Index m, Ipopt::Number* g) override {
        return guarded([&] {
            const Vec values = constraints_->values_on_branch(Eigen::Map<const Vec>(x, n), x0_);
            for (int j = 0; j < m; ++j) g[j] = values[j];
        });
    }

    bool eval_jac_g(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Index m, Ipopt::Index, Ipopt::Index* iRow,
                    Ipopt::Index* jCol, Ipopt::Number* values) override {
        if (!values) {
            for (int j = 0, k = 0; j < m; ++j)
                for (int i = 0; i < n; ++i, ++k) iRow[k] = j, jCol[k] = i;
            return true;
        }
        return guarded([&] {
            const Mat jac = constraints_->jacobian_on_branch(Eigen::Map<const Vec>(x, n), x0_);
            for (int j = 0, k = 0; j < m; ++j)
                for (int i = 0; i < n; ++i, ++k) values[k] = jac(j, i);
        });
    }

    // Ipopt 3.11 has no get_curr_iterate: the iterate is recovered as the recently evaluated
    // point whose objective equals the reported one.
    bool intermediate_callback(Ipopt::AlgorithmMode, Ipopt::Index iter, Ipopt::Number obj_value, Ipopt::Number,
                               Ipopt::Number, Ipopt::Number, Ipopt::Number, Ipopt::Number, Ipopt::Number,
                               Ipopt::Number, Ipopt::Index, const Ipopt::IpoptData*,
                               Ipopt::IpoptCalculatedQuantities*) override {
        if (failure) return false;  // stop the solver: an exception is waiting to be re-raised
        if (iter == 0) return true;  // the start point is already in the history
        const Evaluated* match = nullptr;
        for (auto it = recent_.rbegin(); it != recent_.rend(); ++it)
            if (std::abs(it->J - obj_value) <= 1e-12 * std::max(1.0, std::abs(obj_value))) {
                match = &*it;
                break;
            }
        if (!match && !recent_.empty()) match = &recent_.back();
        if (!match) return true;
        const Vec& previous = result_.history.back().x;
        try {
            book_.record(result_, static_cast<int>(iter), match->x, match->J,
                         match->gradient.size() ? match->gradient.norm() : 0.0, (match->x - previous).norm());
        } catch (...) {
            failure = std::current_exception();
            return false;
        }
        return true;
    }

    void finalize_solution(Ipopt::SolverReturn status, Ipopt::Index n, const Ipopt::Number* x, const Ipopt::Number*,
                           const Ipopt::Number*, Ipopt::Index, const Ipopt::Number*, const Ipopt::Number*,
                           Ipopt::Number obj_value, const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
        final_status = status;
        final_x = Eigen::Map<const Vec>(x, n);
        final_J = obj_value;
    }

private:
    struct Evaluated {
        Vec x;
        double J = 0.0;
        Vec gradient;  // empty when only J was computed
    };

    template <class F>
    bool guarded(F&& body) {
        if (failure) return false;
        try {
            body();
            return true;
        } catch (const NumericalError& e) {
            last_numerical_error = e.what();  // rejected trial point: Ipopt cuts the step back
            return false;
        } catch (...) {
            failure = std::current_exception();
            return false;
        }
    }

    const Evaluated& evaluate(const Vec& x, bool gradient) {
        for (auto it = recent_.rbegin(); it != recent_.rend(); ++it)
            if (it->x == x && (!gradient || it->gradient.size())) return *it;
        ObjectiveValue v = problem_.evaluate(x, gradient);
        if (!std::isfinite(v.J) || (gradient && !v.gradient.allFinite()))
            throw NumericalError("non_finite_objective", fmt::format("J or its gradient is not finite at {}",
                                                                     format_vector(x)));
        recent_.push_back(Evaluated{x, v.J, gradient ? v.gradient : Vec()});
        if (recent_.size() > 64) recent_.pop_front();
        return recent_.back();
    }

    Problem& problem_;
    Vec x0_;
    RunBook& book_;
    OptimizationResult& result_;
    const ConstraintSet* constraints_ = nullptr;
    int n_ = 0, m_ = 0;
    std::deque<Evaluated> recent_;
};

}  // namespace

Options<IpoptOptions> ipopt_options() {
    using O = IpoptOptions;
    Options<O> o;
    o.real("tolerance", &O::tolerance, "", "Ipopt tol (scaled NLP error)").above(0.0);
    o.real("acceptable_tolerance", &O::acceptable_tolerance, "", "Ipopt acceptable_tol").above(0.0);
    o.real("constraint_tolerance", &O::constraint_tolerance, "constraint unit",
           "Ipopt constr_viol_tol; the final point is also checked against it")
        .above(0.0);
    o.integer("max_iterations", &O::max_iterations, "Ipopt max_iter").at_least(1);
    o.integer("limited_memory_history", &O::limited_memory_history, "Ipopt limited_memory_max_history (L-BFGS pairs)")
        .at_least(1);
    o.string("mu_strategy", &O::mu_strategy, "Ipopt mu_strategy (barrier parameter update)")
        .one_of({"monotone", "adaptive"});
    o.boolean("scale_objective", &O::scale_objective, "scale J by 1/|J(x0)| inside Ipopt so its tolerances are relative");
    o.integer("print_level", &O::print_level, "Ipopt print_level (0: silent, 5: verbose)").at_least(0);
    return o;
}

std::string ipopt_status_text(int status) {
    switch (status) {
        case Ipopt::Solve_Succeeded: return "Solve_Succeeded";
        case Ipopt::Solved_To_Acceptable_Level: return "Solved_To_Acceptable_Level";
        case Ipopt::Infeasible_Problem_Detected: return "Infeasible_Problem_Detected";
        case Ipopt::Search_Direction_Becomes_Too_Small: return "Search_Direction_Becomes_Too_Small";
        case Ipopt::Diverging_Iterates: return "Diverging_Iterates";
        case Ipopt::User_Requested_Stop: return "User_Requested_Stop";
        case Ipopt::Feasible_Point_Found: return "Feasible_Point_Found";
        case Ipopt::Maximum_Iterations_Exceeded: return "Maximum_Iterations_Exceeded";
        case Ipopt::Restoration_Failed: return "Restoration_Failed";
        case Ipopt::Error_In_Step_Computation: return "Error_In_Step_Computation";
        case Ipopt::Maximum_CpuTime_Exceeded: return "Maximum_CpuTime_Exceeded";
        case Ipopt::Not_Enough_Degrees_Of_Freedom: return "Not_Enough_Degrees_Of_Freedom";
        case Ipopt::Invalid_Problem_Definition: return "Invalid_Problem_Definition";
        case Ipopt::Invalid_Option: return "Invalid_Option";
        case Ipopt::Invalid_Number_Detected: return "Invalid_Number_Detected";
        case Ipopt::Unrecoverable_Exception: return "Unrecoverable_Exception";
        case Ipopt::NonIpopt_Exception_Thrown: return "NonIpopt_Exception_Thrown";
        case Ipopt::Insufficient_Memory: return "Insufficient_Memory";
        case Ipopt::Internal_Error: return "Internal_Error";
    }
    return fmt::format("unknown Ipopt status {}", status);
}

IpoptOptimizer::IpoptOptimizer(IpoptOptions options) : options_(std::move(options)) {}

OptimizationResult IpoptOptimizer::minimize(Problem& problem, const Vec& x0) {
    const std::string who = "ipopt";
    RunBook book(problem);
    OptimizationResult result;
    check_start(problem, x0, who);  // the TNLP takes the constraints from the problem

    // The start point is evaluated here so that a NumericalError there propagates as such.
    const ObjectiveValue start = problem.evaluate(x0, true);
    book.record(result, 0, x0, start.J, start.gradient.norm(), 0.0);

    Ipopt::SmartPtr<ProblemTnlp> tnlp = new ProblemTnlp(problem, x0, book, result);
    if (options_.scale_objective && std::isfinite(start.J) && start.J != 0.0)
        tnlp->objective_scaling = 1.0 / std::abs(start.J);

    // One Ipopt solve at a time in this process: Debian's Ipopt 3.11 factorizes with sequential
    // MUMPS 5.5, whose Fortran modules hold global state (two concurrent solves crashed in
    // dmumps_load_mem_update). Declared before `app`, so MUMPS is shut down under the lock too.
    // Runs in separate processes (mpirun) are not affected.
    static std::mutex solve_mutex;
    const std::lock_guard<std::mutex> one_solve(solve_mutex);
    Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
    auto& opt = *app->Options();
    opt.SetStringValue("sb", "yes");  // no banner
    opt.SetIntegerValue("print_level", options_.print_level);
    opt.SetStringValue("hessian_approximation", "limited-memory");
    opt.SetIntegerValue("limited_memory_max_history", options_.limited_memory_history);
    opt.SetNumericValue("tol", options_.tolerance);
    opt.SetNumericValue("acceptable_tol", options_.acceptable_tolerance);
    opt.SetNumericValue("constr_viol_tol", options_.constraint_tolerance);
    opt.SetIntegerValue("max_iter", options_.max_iterations);
    opt.SetStringValue("mu_strategy", options_.mu_strategy);
    // Ipopt relaxes every bound by 1e-8 by default; the patches must end exactly feasible.
    opt.SetNumericValue("bound_relax_factor", 0.0);
    if (app->Initialize() != Ipopt::Solve_Succeeded) throw Error("ipopt: IpoptApplication::Initialize failed");

    const Ipopt::ApplicationReturnStatus status = app->OptimizeTNLP(tnlp);
    if (tnlp->failure) std::rethrow_exception(tnlp->failure);

    const bool solved = status == Ipopt::Solve_Succeeded || status == Ipopt::Solved_To_Acceptable_Level;
    Vec x = tnlp->final_x.size() == x0.size() ? tnlp->final_x : result.history.back().x;
    double J = tnlp->final_x.size() == x0.size() ? tnlp->final_J : result.history.back().J;
    std::string reason = fmt::format("Ipopt: {} ({})", ipopt_status_text(status), static_cast<int>(status));
    if (!tnlp->last_numerical_error.empty())
        reason += fmt::format("; trial points it could not evaluate were rejected (last: {})", tnlp->last_numerical_error);
    // Interior-point iterates may end slightly infeasible or (on failure) anywhere: check.
    finish_smooth_run(book, result, problem, x0, x, J, reason, solved, options_.constraint_tolerance);
    return result;
}

}  // namespace flexloc::optim
