// The Python module `flexloc` (pybind11, NumPy arrays in and out): load a case, evaluate J and its
// gradient, get the plants and the closed loop (engine/export.hpp), list the plugins. README.md,
// "Python", documents it; framework/python/tests/ tests it.
//
// Evaluations run with the GIL released. A Case keeps a pool of engine cases (each with its own
// plugin objects, which are not shared between threads, as `flexloc sweep --jobs` does): every
// evaluation takes a free one or builds a new one, so several Python threads evaluate one Case
// at the same time safely.
#include "flexloc/engine/config.hpp"
#include "flexloc/engine/export.hpp"
#include "flexloc/engine/pipeline.hpp"
#include "flexloc/engine/plugin_host.hpp"
#include "flexloc/engine/run.hpp"
#include "engine/process.hpp"

#include "flexloc/errors.hpp"
#include "flexloc/modal.hpp"

#include <fmt/format.h>
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <dlfcn.h>

#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>

namespace py = pybind11;
namespace fs = std::filesystem;
using namespace flexloc;

namespace {

// Plugin objects are created one at a time (the host's factories are not documented thread-safe).
std::mutex& creation_mutex() {
    static std::mutex m;
    return m;
}

// The plugins next to this module: <prefix>/lib/flexloc/plugins for a module in
// <prefix>/lib/python3/dist-packages (build tree and installation), then FLEXLOC_PLUGIN_PATH.
std::shared_ptr<const engine::PluginHost> plugin_host() {
    static std::shared_ptr<const engine::PluginHost> host;
    std::lock_guard<std::mutex> lock(creation_mutex());
    if (!host) {
        Dl_info info{};
        dladdr(reinterpret_cast<void*>(&plugin_host), &info);
        const fs::path module = fs::weakly_canonical(fs::path(info.dli_fname ? info.dli_fname : ""));
        // default_directories() takes <prefix>/bin/<executable> and adds lib/flexloc/plugins.
        const fs::path stand_in = module.parent_path() / ".." / ".." / ".." / "bin" / "flexloc";
        host = std::make_shared<const engine::PluginHost>(engine::PluginHost::default_directories(stand_in.lexically_normal().string()));
    }
    return host;
}

// A Python value as the TOML text of a --set assignment.
std::string toml_value(const py::handle& v) {
    if (py::isinstance<py::bool_>(v)) return v.cast<bool>() ? "true" : "false";
    if (py::isinstance<py::int_>(v)) return std::to_string(v.cast<long long>());
    if (py::isinstance<py::float_>(v)) return fmt::format("{:.17g}", v.cast<double>());
    if (py::isinstance<py::str>(v)) return v.cast<std::string>();  // Config::apply_override takes bare strings
    if (py::isinstance<py::dict>(v)) {
        std::vector<std::string> parts;
        for (auto [k, item] : v.cast<py::dict>()) parts.push_back(py::str(k).cast<std::string>() + " = " + toml_value(item));
        return fmt::format("{{{}}}", fmt::join(parts, ", "));
    }
    if (py::isinstance<py::sequence>(v) || py::hasattr(v, "tolist")) {
        const py::object list = py::hasattr(v, "tolist") ? v.attr("tolist")() : py::reinterpret_borrow<py::object>(v);
        std::vector<std::string> parts;
        for (const py::handle item : list) parts.push_back(toml_value(item));
        return fmt::format("[{}]", fmt::join(parts, ", "));
    }
    throw py::type_error(fmt::format("set: cannot write a {} as a config value", py::str(py::type::of(v)).cast<std::string>()));
}

py::object to_python(const engine::ExportValue& v) {
    using Kind = engine::ExportValue::Kind;
    switch (v.kind) {
        case Kind::scalar: return py::float_(v.scalar);
        case Kind::vector: return py::cast(v.vector);
        case Kind::matrix: return py::cast(v.matrix);
        case Kind::stack: {
            const py::ssize_t n = static_cast<py::ssize_t>(v.stack.size());
            const py::ssize_t r = n ? v.stack[0].rows() : 0, c = n ? v.stack[0].cols() : 0;
            py::array_t<double> a({n, r, c});
            auto view = a.mutable_unchecked<3>();
            for (py::ssize_t k = 0; k < n; ++k)
                for (py::ssize_t i = 0; i < r; ++i)
                    for (py::ssize_t j = 0; j < c; ++j) view(k, i, j) = v.stack[static_cast<size_t>(k)](i, j);
            return a;
        }
        case Kind::text: return py::str(v.text);
        case Kind::texts: return py::cast(v.texts);
        case Kind::record: {
            py::dict d;
            for (const engine::ExportField& f : v.fields) d[py::str(f.name)] = to_python(f.value);
            return d;
        }
        case Kind::records: {
            py::list l;
            for (const engine::ExportValue& r : v.records) l.append(to_python(r));
            return l;
        }
    }
    return py::none();
}

/// The result of Case.evaluate.
struct PyEvaluation {
    double J = 0.0;
    std::optional<Vec> gradient;
    bool closed_loop_stable = false;
    double stability_margin = 0.0;
    std::map<std::string, double> scalars;
    std::map<std::string, Table> tables;
    std::vector<std::string> warnings;
    std::vector<std::string> notes;
};

class PyCase {
public:
    PyCase(const std::string& path, const std::map<std::string, py::object>& set)
        : host_(plugin_host()), config_(load(path, set)) {
        std::lock_guard<std::mutex> lock(creation_mutex());
        idle_.push_back(std::make_unique<engine::Case>(engine::load_case(config_, *host_)));
        const engine::Case& c = *idle_.front();
        variables_ = c.variables;
        bounds_ = c.bounds;
        x0_ = c.x0;
        structure_ = c.structure_plugin;
        controller_ = c.controller_plugin;
    }

    const std::vector<std::string>& variables() const { return variables_; }
    const Bounds& bounds() const { return bounds_; }
    const Vec& x0() const { return x0_; }
    const std::string& structure() const { return structure_; }
    const std::string& controller() const { return controller_; }
    const engine::Config& config() const { return config_; }
    const engine::PluginHost& host() const { return *host_; }

    /// Runs f(case) on a case no other thread is using, with the GIL released.
    template <class F>
    auto with_case(F&& f) {
        py::gil_scoped_release release;
        struct Lease {
            PyCase& owner;
            std::unique_ptr<engine::Case> c;
            ~Lease() { owner.give_back(std::move(c)); }
        } lease{*this, take()};
        return f(static_cast<const engine::Case&>(*lease.c));
    }

    /// x, or the start point when x is None; a wrong size is an Error naming the variables.
    Vec design(const std::optional<Vec>& x) const {
        if (!x) return x0_;
        if (x->size() != x0_.size())
            throw Error(fmt::format("design vector has {} entries, expected {} ({})", x->size(), x0_.size(),
                                    fmt::join(variables_, ", ")));
        return *x;
    }

private:
    static engine::Config load(const std::string& path, const std::map<std::string, py::object>& set) {
        engine::Config config = engine::Config::load(path);
        for (const auto& [key, value] : set) config.apply_override(key + "=" + toml_value(value));
        return config;
    }

    std::unique_ptr<engine::Case> take() {
        {
            std::lock_guard<std::mutex> lock(pool_mutex_);
            if (!idle_.empty()) {
                std::unique_ptr<engine::Case> c = std::move(idle_.back());
                idle_.pop_back();
                return c;
            }
        }
        std::lock_guard<std::mutex> lock(creation_mutex());
        return std::make_unique<engine::Case>(engine::load_case(config_, *host_));
    }

    void give_back(std::unique_ptr<engine::Case> c) {
        std::lock_guard<std::mutex> lock(pool_mutex_);
        idle_.push_back(std::move(c));
    }

    std::shared_ptr<const engine::PluginHost> host_;
    engine::Config config_;
    std::mutex pool_mutex_;
    std::vector<std::unique_ptr<engine::Case>> idle_;  ///< cases not in use by a thread
    std::vector<std::string> variables_;
    Bounds bounds_;
    Vec x0_;
    std::string structure_, controller_;
};

// The generalized plant at x (block-diagonalized with block_diagonal), with the modal plant's
// derivatives propagated when asked; the bounds are checked as for an evaluation.
engine::ExportValue plant_at(const engine::Case& c, const Vec& x, bool block_diagonal, bool derivatives) {
    for (int i = 0; i < x.size(); ++i)
        if (!(x[i] >= c.bounds.lower[i] && x[i] <= c.bounds.upper[i]))
            throw Error(fmt::format("design variable {} = {} is outside its bounds [{}, {}]", c.variables[i], x[i],
                                    c.bounds.lower[i], c.bounds.upper[i]));
    const ModalPlant modal = c.structure->modal_plant(x, derivatives);
    const GeneralizedPlant g = c.weighting->generalized_plant(modal);
    engine::ExportValue out = engine::export_plant(block_diagonal ? block_diagonalize(g) : g, derivatives);
    out.add("modal", engine::export_modal(modal, derivatives));
    return out;
}

// The config of one optimize() call: the case's, with a fresh [optimizer] section when
// `optimizer` names another plugin than the config's (whose settings apply to its own plugin
// only, as in `flexloc compare`), and every keyword as optimizer.KEY=VALUE (errors name it as
// `--set optimizer.KEY=VALUE`).
engine::Config optimizer_config(const engine::Config& base, const std::optional<std::string>& optimizer,
                                const py::kwargs& params) {
    engine::Config config = base;
    if (optimizer && *optimizer != base.plugin_name("optimizer", "gradient_descent")) {
        toml::table root = base.root();
        root.erase("optimizer");
        std::ostringstream text;
        text << root;
        config = engine::Config::parse(text.str(), base.path());
        config.apply_override("optimizer.plugin=" + *optimizer);
    }
    for (const auto& [key, value] : params)
        config.apply_override("optimizer." + py::str(key).cast<std::string>() + "=" + toml_value(value));
    return config;
}

py::dict run_result(const engine::RunResult& r, const std::string& result_json) {
    py::dict out = py::module_::import("json").attr("loads")(result_json);
    out["x0"] = r.x0;
    out["x"] = r.optimization.x;
    out["gradient"] = r.final_evaluation.gradient;
    const py::ssize_t n = static_cast<py::ssize_t>(r.history.size());
    const py::ssize_t nx = r.x0.size();
    py::array_t<double> x({n, nx}), J(n), gradient_norm(n), step(n);
    py::array_t<int> iteration(n), f_evals(n), g_evals(n);
    for (py::ssize_t k = 0; k < n; ++k) {
        const IterationRecord& rec = r.history[static_cast<size_t>(k)];
        for (py::ssize_t i = 0; i < nx; ++i) x.mutable_at(k, i) = rec.x[i];
        J.mutable_at(k) = rec.J;
        gradient_norm.mutable_at(k) = rec.gradient_norm;
        step.mutable_at(k) = rec.step;
        iteration.mutable_at(k) = rec.iteration;
        f_evals.mutable_at(k) = rec.f_evals;
        g_evals.mutable_at(k) = rec.g_evals;
    }
    out["history"] = py::dict(py::arg("iteration") = iteration, py::arg("x") = x, py::arg("J") = J,
                              py::arg("gradient_norm") = gradient_norm, py::arg("step") = step,
                              py::arg("f_evals") = f_evals, py::arg("g_evals") = g_evals);
    return out;
}

void register_errors(py::module_& m) {
    // Handles that live as long as the interpreter (no destructor runs after finalization).
    static PyObject* base = py::exception<Error>(m, "Error", PyExc_RuntimeError).release().ptr();
    static PyObject* config = py::exception<ConfigError>(m, "ConfigError", base).release().ptr();
    static PyObject* numerical = py::exception<NumericalError>(m, "NumericalError", base).release().ptr();
    static PyObject* plugin = py::exception<PluginError>(m, "PluginError", base).release().ptr();
    py::register_exception_translator([](std::exception_ptr p) {
        auto raise = [](PyObject* type, const char* what, const std::vector<std::pair<const char*, py::object>>& attrs) {
            py::object error = py::reinterpret_borrow<py::object>(type)(what);
            for (const auto& [name, value] : attrs) error.attr(name) = value;
            PyErr_SetObject(type, error.ptr());
        };
        try {
            if (p) std::rethrow_exception(p);
        } catch (const ConfigError& e) {
            raise(config, e.what(), {{"file", py::str(e.where().file)}, {"line", py::int_(e.where().line)},
                                     {"key", py::str(e.key())}, {"fix", py::str(e.fix())}});
        } catch (const NumericalError& e) {
            raise(numerical, e.what(), {{"condition", py::str(e.condition())}});
        } catch (const PluginError& e) {
            raise(plugin, e.what(), {});
        } catch (const Error& e) {
            raise(base, e.what(), {});
        }
    });
}

}  // namespace

PYBIND11_MODULE(flexloc, m) {
    m.doc() = "flexloc: closed-loop actuator/sensor placement on flexible structures (see README.md, Python)";
    engine::tune_process();  // one OpenBLAS thread, as the command line: the same bits as `flexloc eval`
    register_errors(m);

    py::class_<Table>(m, "Table", "a labelled table of an evaluation (e.g. Tables 6.3-6.5): values[i, j] is row i, column j")
        .def_readonly("title", &Table::title)
        .def_readonly("columns", &Table::columns, "column labels")
        .def_readonly("rows", &Table::rows, "row labels (e.g. the plant's states)")
        .def_readonly("values", &Table::values, "len(rows) x len(columns)")
        .def("__repr__", [](const Table& t) { return fmt::format("<flexloc.Table {}: {} x {}>", t.title, t.rows.size(), t.columns.size()); });

    py::class_<PyEvaluation>(m, "Evaluation", "J = H2^2, its gradient and the objective's diagnostics at one x")
        .def_readonly("J", &PyEvaluation::J)
        .def_property_readonly("gradient", [](const PyEvaluation& e) { return e.gradient; },  // a writable copy
                               "dJ/dx (None when not asked for)")
        .def_readonly("closed_loop_stable", &PyEvaluation::closed_loop_stable)
        .def_readonly("stability_margin", &PyEvaluation::stability_margin, "max Re(lambda(A_c))")
        .def_readonly("scalars", &PyEvaluation::scalars, "gamma_min, gamma, closed_loop_hinf (with report=True), ...")
        .def_readonly("tables", &PyEvaluation::tables, "with tables=True: the objective's tables by key (e.g. table_6_3)")
        .def_readonly("warnings", &PyEvaluation::warnings)
        .def_readonly("notes", &PyEvaluation::notes, "what the objective says its values mean (with report=True)")
        .def("__repr__", [](const PyEvaluation& e) { return fmt::format("<flexloc.Evaluation J={:.9g}>", e.J); });

    py::class_<PyCase>(m, "Case", "a case wired from a TOML config (flexloc.load)")
        .def_property_readonly("variables", &PyCase::variables, "names of the design variables")
        .def_property_readonly("bounds", [](const PyCase& c) { return py::make_tuple(Vec(c.bounds().lower), Vec(c.bounds().upper)); },
                               "(lower, upper) arrays")
        .def_property_readonly("x0", [](const PyCase& c) { return Vec(c.x0()); }, "the config's start point (a copy)")
        .def_property_readonly("structure", &PyCase::structure)
        .def_property_readonly("controller", &PyCase::controller)
        .def_property_readonly("config_toml", [](const PyCase& c) { return c.config().resolved_toml(); },
                               "the configuration after the overrides, as TOML")
        .def(
            "evaluate",
            [](PyCase& self, std::optional<Vec> x, bool gradient, bool report, bool tables) {
                const Vec point = self.design(x);
                EvaluationRequest request;
                request.gradient = gradient;
                request.report = report;
                request.tables = tables;
                const Evaluation ev = self.with_case([&](const engine::Case& c) { return engine::evaluate(c, point, request).evaluation; });
                PyEvaluation out{ev.J, std::nullopt, ev.closed_loop_stable, ev.stability_margin, ev.scalars, ev.tables, ev.warnings,
                                 ev.notes};
                if (gradient) out.gradient = ev.gradient;
                return out;
            },
            py::arg("x") = py::none(), py::arg("gradient") = true, py::arg("report") = false, py::arg("tables") = false,
            "J and (with gradient) dJ/dx at x (default: the start point); raises NumericalError naming the failed condition")
        .def(
            "plant",
            [](PyCase& self, std::optional<Vec> x, bool block_diagonal, bool derivatives) {
                const Vec point = self.design(x);
                const engine::ExportValue v =
                    self.with_case([&](const engine::Case& c) { return plant_at(c, point, block_diagonal, derivatives); });
                return to_python(v);
            },
            py::arg("x") = py::none(), py::arg("block_diagonal") = false, py::arg("derivatives") = false,
            "the generalized plant at x as a dict: A, B1, B2, C1, C2, D11..D22, B, C, D, labels, modal (the modal "
            "plant); block_diagonal=True after Thm 2.6.1; derivatives=True adds dA, dB1, ... (shape n_x, rows, cols)")
        .def(
            "closed_loop",
            [](PyCase& self, std::optional<Vec> x) {
                const Vec point = self.design(x);
                const engine::ExportValue v = self.with_case([&](const engine::Case& c) { return engine::export_case(c, point, false); });
                if (!v.has("cl"))
                    throw Error(fmt::format("controller {} designs no controller, so there is no closed loop", self.controller()));
                py::dict d = to_python(v.at("cl"));
                d["controller"] = to_python(v.at("K"));
                d["J"] = v.at("J").scalar;
                return d;
            },
            py::arg("x") = py::none(),
            "the closed loop (4.75) at x as a dict: A, B, C, D, labels, controller (A, B, C, D of A_K..D_K), J")
        .def(
            "optimize",
            [](PyCase& self, std::optional<std::string> optimizer, std::optional<Vec> x0, py::kwargs params) {
                const engine::Config config = optimizer_config(self.config(), optimizer, params);
                const Vec start = x0 ? self.design(x0) : Vec();  // empty: the case's start (OptimizeOptions::x0)
                engine::RunResult r;
                std::string result_json;
                {
                    py::gil_scoped_release release;
                    std::unique_ptr<engine::Case> c;
                    {
                        std::lock_guard<std::mutex> lock(creation_mutex());
                        c = std::make_unique<engine::Case>(engine::load_case(config, self.host(), true));
                    }
                    const std::shared_ptr<Optimizer> opt = engine::create_optimizer(*c, self.host());
                    engine::OptimizeOptions options;
                    options.x0 = start;
                    r = engine::optimize(*c, *opt, options);
                    result_json = engine::result_json(*c, r).dump();
                }
                return run_result(r, result_json);
            },
            py::arg("optimizer") = py::none(), py::arg("x0") = py::none(),
            "optimizes from x0 (default: the start point) with the config's optimizer or the one named, keywords "
            "setting its parameters (optimize(optimizer='ipopt', max_iterations=50)); returns result.json's content "
            "(x, J, x0, J0, iterations, converged, stop_reason, ...) with arrays, and history (a dict of arrays)")
        .def(
            "export",
            [](PyCase& self, std::optional<Vec> x, std::optional<std::string> path, bool derivatives) -> py::object {
                const Vec point = self.design(x);
                const engine::ExportValue v = self.with_case([&](const engine::Case& c) {
                    engine::ExportValue tree = engine::export_case(c, point, derivatives);
                    if (path) engine::write_export(tree, *path);
                    return tree;
                });
                return to_python(v);
            },
            py::arg("x") = py::none(), py::arg("path") = py::none(), py::arg("derivatives") = false,
            "everything `flexloc export` writes, as a dict; with path also written (.mat or .json)");

    m.def(
        "load",
        [](const std::string& path, std::optional<std::map<std::string, py::object>> set) {
            return std::make_unique<PyCase>(path, set.value_or(std::map<std::string, py::object>{}));
        },
        py::arg("path"), py::arg("set") = py::none(),
        "loads a case: flexloc.load('configs/thesis/beam_6_1.toml', set={'controller.alpha': 30}); a config "
        "problem raises ConfigError naming file, line and key");
    m.def(
        "plugins",
        []() {
            const std::shared_ptr<const engine::PluginHost> host = plugin_host();
            py::list out;
            for (const PluginInfo& p : host->plugins()) {
                py::list params;
                for (const ParameterSpec& s : p.parameters)
                    params.append(py::dict(py::arg("name") = s.name, py::arg("type") = to_string(s.type),
                                           py::arg("unit") = s.unit, py::arg("description") = s.description,
                                           py::arg("required") = s.required()));
                out.append(py::dict(py::arg("name") = p.name, py::arg("kind") = to_string(p.kind),
                                    py::arg("version") = p.version, py::arg("description") = p.description,
                                    py::arg("library") = host->library_path(p.name, p.kind), py::arg("parameters") = params));
            }
            return out;
        },
        "every discovered plugin: name, kind, version, description, library, parameters");
    m.def("mat_export_available", &engine::mat_export_available, "True when this build writes MAT files (matio)");
}
