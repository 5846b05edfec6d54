#include "engine/plugin_contract.hpp"

#include "flexloc/errors.hpp"

#include <fmt/format.h>

#include <cmath>

namespace flexloc::engine {

namespace {

// "structure plugin 'beam' broke the plugin contract (rule modal_plant.shape): ..."
[[noreturn]] void broken(const std::string& kind, const std::string& plugin, const std::string& rule,
                         const std::string& what) {
    throw Error(fmt::format("{} plugin '{}' broke the plugin contract (rule {}): {} (see the SDK header {}.hpp and "
                            "docs/design.md, \"Derivative contract\")",
                            kind, plugin, rule, what, kind));
}

[[noreturn]] void not_finite(const std::string& kind, const std::string& plugin, const std::string& what) {
    throw NumericalError("plugin_value_not_finite",
                         fmt::format("{} plugin '{}' returned a value that is not finite: {}", kind, plugin, what));
}

std::string shape(Eigen::Index rows, Eigen::Index cols) { return fmt::format("{} x {}", rows, cols); }

// The shape, derivative and finiteness rules of one plugin's value; rules are named
// `<prefix>.<rule>` (modal_plant.shape, generalized_plant.derivatives, ...).
struct ContractChecker {
    const char* kind;    // "structure", "weighting"
    const char* prefix;  // "modal_plant", "generalized_plant"
    const std::string& plugin;
    int design_size;
    bool derivatives;

    void fail(const std::string& rule, const std::string& what) const {
        broken(kind, plugin, fmt::format("{}.{}", prefix, rule), what);
    }

    // `name` is a callable giving the name, formatted only for the message (the check runs on
    // every derivative matrix of every evaluation).
    template <class T, class Name>
    void finite(const T& value, const Name& name) const {
        if (std::isfinite(value.sum())) return;  // a NaN or Inf entry makes the sum NaN or Inf
        for (Eigen::Index j = 0; j < value.cols(); ++j)
            for (Eigen::Index i = 0; i < value.rows(); ++i)
                if (!std::isfinite(value(i, j)))
                    not_finite(kind, plugin,
                               value.cols() == 1 ? fmt::format("{}[{}] = {}", name(), i, value(i, j))
                                                 : fmt::format("{}({}, {}) = {}", name(), i, j, value(i, j)));
    }

    template <class T>
    void value(const Differentiable<T>& v, const std::string& name, Eigen::Index rows, Eigen::Index cols) const {
        if (v.value.rows() != rows || v.value.cols() != cols)
            fail("shape", fmt::format("{} is {}, expected {}", name, shape(v.value.rows(), v.value.cols()),
                                                  shape(rows, cols)));
        finite(v.value, [&] { return name; });
        const auto count = static_cast<int>(v.d.size());
        if (derivatives && count != design_size)
            fail("derivatives",
                 fmt::format("{} carries {} derivatives, expected {} (one per design variable; an x-independent "
                             "quantity carries zero matrices, an empty list is not zero)",
                             name, count, design_size));
        if (!derivatives && count != 0 && count != design_size)
            fail("derivatives",
                 fmt::format("{} carries {} derivatives, expected none (not requested) or {}", name, count, design_size));
        for (int k = 0; k < count; ++k) {
            auto dname = [&] { return fmt::format("d{}/dx{}", name, k); };
            if (v.d[k].rows() != rows || v.d[k].cols() != cols)
                fail("derivative_shape",
                     fmt::format("{} is {}, expected {} like {}", dname(), shape(v.d[k].rows(), v.d[k].cols()),
                                 shape(rows, cols), name));
            finite(v.d[k], dname);
        }
    }

    void labels(const std::vector<std::string>& list, const std::string& name, Eigen::Index expected) const {
        if (!list.empty() && static_cast<Eigen::Index>(list.size()) != expected)
            fail("labels", fmt::format("{} has {} names for {} channels", name, list.size(), expected));
    }
};

}  // namespace

int check_design_space(const std::string& plugin, const std::vector<std::string>& variables, const Bounds& bounds,
                       const Vec& x0) {
    const auto n = static_cast<Eigen::Index>(variables.size());
    auto fail = [&](const std::string& what) { broken("structure", plugin, "design_space", what); };
    if (n == 0) fail("design_variables() is empty");
    if (bounds.lower.size() != n || bounds.upper.size() != n)
        fail(fmt::format("design_bounds() has {} lower and {} upper bounds for {} design variables", bounds.lower.size(),
                         bounds.upper.size(), n));
    if (x0.size() != n) fail(fmt::format("initial_design() has {} entries for {} design variables", x0.size(), n));
    for (Eigen::Index i = 0; i < n; ++i) {
        if (std::isnan(bounds.lower[i]) || std::isnan(bounds.upper[i]) || !(bounds.lower[i] <= bounds.upper[i]))
            fail(fmt::format("design_bounds() of {} are [{}, {}]", variables[i], bounds.lower[i], bounds.upper[i]));
        if (!std::isfinite(x0[i])) not_finite("structure", plugin, fmt::format("initial_design() {} = {}", variables[i], x0[i]));
    }
    return static_cast<int>(n);
}

void check_modal_plant(const std::string& plugin, const ModalPlant& plant, int design_size, bool derivatives) {
    const ContractChecker check{"structure", "modal_plant", plugin, design_size, derivatives};
    const Eigen::Index N = plant.omega.value.size();
    if (N == 0) check.fail("shape", "omega is empty (no modes)");
    check.value(plant.omega, "omega", N, 1);
    for (Eigen::Index i = 0; i < N; ++i)
        if (!(plant.omega.value[i] > 0.0))
            check.fail("omega_positive",
                       fmt::format("omega[{}] = {} (the first modal form divides by omega; rigid-body modes are not "
                                   "supported)",
                                   i, plant.omega.value[i]));
    if (plant.zeta.size() != N)
        check.fail("shape", fmt::format("zeta has {} entries for {} modes", plant.zeta.size(), N));
    check.finite(plant.zeta, [] { return std::string("zeta"); });
    for (Eigen::Index i = 0; i < N; ++i)
        if (plant.zeta[i] < 0.0) check.fail("zeta_nonnegative", fmt::format("zeta[{}] = {}", i, plant.zeta[i]));

    const Eigen::Index nd = plant.disturbance_input.value.cols();
    const Eigen::Index nu = plant.control_input.value.cols();
    const Eigen::Index ne = plant.error_output.value.rows();
    check.value(plant.disturbance_input, "disturbance_input", N, nd);
    check.value(plant.control_input, "control_input", N, nu);
    check.value(plant.sensor_output, "sensor_output", nu, N);
    check.value(plant.error_output, "error_output", ne, N);
    check.labels(plant.disturbance_labels, "disturbance_labels", nd);
    check.labels(plant.pair_labels, "pair_labels", nu);
    check.labels(plant.error_labels, "error_labels", ne);
}

void check_generalized_plant(const std::string& plugin, const GeneralizedPlant& g, const ModalPlant& modal,
                             int design_size, bool derivatives) {
    const ContractChecker check{"weighting", "generalized_plant", plugin, design_size, derivatives};
    const Eigen::Index N = modal.modes();
    const Eigen::Index nd = modal.disturbance_input.value.cols(), nu = modal.control_input.value.cols();
    const Eigen::Index ny = modal.sensor_output.value.rows(), ne = modal.error_output.value.rows();
    const Eigen::Index n = g.A.value.rows(), nw = nd + ny, nz = nu + ne;
    check.value(g.A, "A", n, n);
    check.value(g.B1, "B1", n, nw);
    check.value(g.B2, "B2", n, nu);
    check.value(g.C1, "C1", nz, n);
    check.value(g.C2, "C2", ny, n);
    check.value(g.D11, "D11", nz, nw);
    check.value(g.D12, "D12", nz, nu);
    check.value(g.D21, "D21", ny, nw);
    check.value(g.D22, "D22", ny, nu);
    if (g.physical_states != 2 * N || g.physical_states > n)
        check.fail("physical_states", fmt::format("physical_states = {} for {} modes and {} states (the 2 N physical "
                                                  "states come first)",
                                                  g.physical_states, N, n));
    Eigen::Index next = 0;
    for (const ModalBlock& b : g.blocks) {
        if (b.offset != next || (b.size != 1 && b.size != 2) || b.offset + b.size > n)
            check.fail("blocks", fmt::format("block at offset {} of size {} (expected offset {}, size 1 or 2, within {} "
                                             "states)",
                                             b.offset, b.size, next, n));
        next = b.offset + b.size;
    }
    if (next != n) check.fail("blocks", fmt::format("the blocks cover {} of {} states", next, n));
    check.labels(g.w_labels, "w_labels", nw);
    check.labels(g.z_labels, "z_labels", nz);
    check.labels(g.u_labels, "u_labels", nu);
    check.labels(g.y_labels, "y_labels", ny);
}

void check_evaluation(const std::string& plugin, const Evaluation& evaluation, int design_size,
                      const EvaluationRequest& request) {
    if (!std::isfinite(evaluation.J)) not_finite("controller", plugin, fmt::format("J = {}", evaluation.J));
    const auto size = evaluation.gradient.size();
    if (request.gradient && size != design_size)
        broken("controller", plugin, "evaluate.gradient",
               size == 0 ? fmt::format("the gradient was requested and is empty; expected {} entries, one per design "
                                       "variable",
                                       design_size)
                         : fmt::format("the gradient has {} entries, expected {} (one per design variable)", size,
                                       design_size));
    if (!request.gradient && size != 0 && size != design_size)
        broken("controller", plugin, "evaluate.gradient",
               fmt::format("the gradient has {} entries, expected none (not requested) or {}", size, design_size));
    for (Eigen::Index i = 0; i < size; ++i)
        if (!std::isfinite(evaluation.gradient[i]))
            not_finite("controller", plugin, fmt::format("dJ/dx{} = {}", i, evaluation.gradient[i]));
    // The host prints tables by their labels: one label per row and per column of values.
    for (const auto& [key, table] : evaluation.tables)
        if (table.values.rows() != static_cast<Eigen::Index>(table.rows.size()) ||
            table.values.cols() != static_cast<Eigen::Index>(table.columns.size()))
            broken("controller", plugin, "evaluate.tables",
                   fmt::format("table '{}' has {} values but {} row and {} column labels", key,
                               shape(table.values.rows(), table.values.cols()), table.rows.size(), table.columns.size()));
}

}  // namespace flexloc::engine
