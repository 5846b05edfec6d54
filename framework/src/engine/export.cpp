#include "flexloc/engine/export.hpp"

#include "engine/files.hpp"

#include "flexloc/errors.hpp"
#include "flexloc/modal.hpp"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <cctype>
#include <cmath>
#include <filesystem>
#include <system_error>

#ifdef FLEXLOC_HAVE_MATIO
#include <matio.h>
#endif

namespace flexloc::engine {

namespace fs = std::filesystem;
using Kind = ExportValue::Kind;

const ExportValue& ExportValue::at(const std::string& name) const {
    for (const ExportField& f : fields)
        if (f.name == name) return f.value;
    throw Error(fmt::format("export: no field '{}'", name));
}

bool ExportValue::has(const std::string& name) const {
    for (const ExportField& f : fields)
        if (f.name == name) return true;
    return false;
}

ExportValue& ExportValue::add(const std::string& name, ExportValue value) {
    fields.push_back({name, std::move(value)});
    return fields.back().value;
}

ExportValue export_scalar(double v) {
    ExportValue e;
    e.kind = Kind::scalar;
    e.scalar = v;
    return e;
}
ExportValue export_vector(const Vec& v) {
    ExportValue e;
    e.kind = Kind::vector;
    e.vector = v;
    return e;
}
ExportValue export_matrix(const Mat& m) {
    ExportValue e;
    e.kind = Kind::matrix;
    e.matrix = m;
    return e;
}
ExportValue export_text(std::string s) {
    ExportValue e;
    e.kind = Kind::text;
    e.text = std::move(s);
    return e;
}
ExportValue export_texts(std::vector<std::string> s) {
    ExportValue e;
    e.kind = Kind::texts;
    e.texts = std::move(s);
    return e;
}

namespace {

// A state-space struct as MATLAB's ss() takes it: A, B, C, D with the labels of states, inputs, outputs.
ExportValue& add_state_space(ExportValue& parent, const std::string& name, const Mat& A, const Mat& B, const Mat& C,
                             const Mat& D, const std::vector<std::string>& states,
                             const std::vector<std::string>& inputs, const std::vector<std::string>& outputs) {
    ExportValue& s = parent.add(name, ExportValue{});
    s.add("A", export_matrix(A));
    s.add("B", export_matrix(B));
    s.add("C", export_matrix(C));
    s.add("D", export_matrix(D));
    s.add("state_labels", export_texts(states));
    s.add("input_labels", export_texts(inputs));
    s.add("output_labels", export_texts(outputs));
    return s;
}

ExportValue export_stack(const std::vector<Mat>& d) {
    ExportValue e;
    e.kind = Kind::stack;
    e.stack = d;
    return e;
}

// d omega / dx as N x n (column k: d/dx_k).
Mat columns_of(const std::vector<Vec>& d, Eigen::Index rows) {
    Mat m(rows, static_cast<Eigen::Index>(d.size()));
    for (size_t k = 0; k < d.size(); ++k) m.col(static_cast<Eigen::Index>(k)) = d[k];
    return m;
}

// A MATLAB identifier: letters, digits, underscores, starting with a letter, at most 63 long.
std::string field_name(const std::string& key) {
    std::string out;
    for (char ch : key) out += std::isalnum(static_cast<unsigned char>(ch)) ? ch : '_';
    if (out.empty() || !std::isalpha(static_cast<unsigned char>(out[0]))) out = "s_" + out;
    return out.substr(0, 63);
}

std::vector<std::string> concat(std::vector<std::string> a, const std::vector<std::string>& b) {
    a.insert(a.end(), b.begin(), b.end());
    return a;
}

ExportValue export_weights(const SignalWeights& w) {
    auto list = [](const std::vector<TransferFunction>& tfs) {
        ExportValue e;
        e.kind = Kind::records;
        for (const TransferFunction& tf : tfs) {
            ExportValue r;
            r.add("num", export_vector(Eigen::Map<const Vec>(tf.num.data(), static_cast<Eigen::Index>(tf.num.size()))));
            r.add("den", export_vector(Eigen::Map<const Vec>(tf.den.data(), static_cast<Eigen::Index>(tf.den.size()))));
            e.records.push_back(std::move(r));
        }
        return e;
    };
    ExportValue r;
    r.add("disturbance", list(w.disturbance));
    r.add("error", list(w.error));
    r.add("control", list(w.control));
    r.add("sensor_noise", list(w.sensor_noise));
    return r;
}

}  // namespace

ExportValue export_plant(const GeneralizedPlant& p, bool derivatives) {
    ExportValue r;
    const std::pair<const char*, const DMat*> parts[] = {{"A", &p.A},     {"B1", &p.B1},   {"B2", &p.B2},
                                                         {"C1", &p.C1},   {"C2", &p.C2},   {"D11", &p.D11},
                                                         {"D12", &p.D12}, {"D21", &p.D21}, {"D22", &p.D22}};
    for (const auto& [name, m] : parts) r.add(name, export_matrix(m->value));
    Mat B(p.B1.value.rows(), p.B1.value.cols() + p.B2.value.cols());
    B << p.B1.value, p.B2.value;
    Mat C(p.C1.value.rows() + p.C2.value.rows(), p.C1.value.cols());
    C << p.C1.value, p.C2.value;
    Mat D(C.rows(), B.cols());
    D << p.D11.value, p.D12.value, p.D21.value, p.D22.value;
    r.add("B", export_matrix(B));
    r.add("C", export_matrix(C));
    r.add("D", export_matrix(D));
    r.add("state_labels", export_texts(state_labels(p)));
    r.add("w_labels", export_texts(p.w_labels));
    r.add("z_labels", export_texts(p.z_labels));
    r.add("u_labels", export_texts(p.u_labels));
    r.add("y_labels", export_texts(p.y_labels));
    r.add("input_labels", export_texts(concat(p.w_labels, p.u_labels)));
    r.add("output_labels", export_texts(concat(p.z_labels, p.y_labels)));
    r.add("block_diagonal", export_scalar(p.block_diagonal ? 1.0 : 0.0));
    r.add("physical_states", export_scalar(p.physical_states));
    if (derivatives)
        for (const auto& [name, m] : parts)
            if (m->has_derivatives()) r.add(std::string("d") + name, export_stack(m->d));
    return r;
}

ExportValue export_modal(const ModalPlant& m, bool derivatives) {
    ExportValue r;
    r.add("omega", export_vector(m.omega.value));
    r.add("zeta", export_vector(m.zeta));
    const std::pair<const char*, const DMat*> parts[] = {{"disturbance_input", &m.disturbance_input},
                                                         {"control_input", &m.control_input},
                                                         {"sensor_output", &m.sensor_output},
                                                         {"error_output", &m.error_output}};
    for (const auto& [name, d] : parts) r.add(name, export_matrix(d->value));
    r.add("disturbance_labels", export_texts(m.disturbance_labels));
    r.add("pair_labels", export_texts(m.pair_labels));
    r.add("error_labels", export_texts(m.error_labels));
    if (derivatives && m.omega.has_derivatives()) {
        r.add("d_omega", export_matrix(columns_of(m.omega.d, m.omega.value.size())));
        for (const auto& [name, d] : parts)
            if (d->has_derivatives()) r.add(std::string("d_") + name, export_stack(d->d));
    }
    return r;
}

ExportValue export_evaluation(const Case& c, const Vec& x, const PipelineResult& result, bool derivatives) {
    const Evaluation& ev = result.evaluation;
    ExportValue root;
    root.add("format", export_text("flexloc export 1"));
    root.add("structure", export_text(c.structure_plugin));
    root.add("weighting", export_text(c.weighting_plugin));
    root.add("controller", export_text(c.controller_plugin));
    root.add("variables", export_texts(c.variables));
    root.add("x", export_vector(x));
    root.add("J", export_scalar(ev.J));
    root.add("gradient", export_vector(ev.gradient));
    root.add("closed_loop_stable", export_scalar(ev.closed_loop_stable ? 1.0 : 0.0));
    root.add("stability_margin", export_scalar(ev.stability_margin));
    for (const char* key : {"gamma", "gamma_min"})
        if (ev.scalars.count(key)) root.add(key, export_scalar(ev.scalars.at(key)));
    ExportValue& scalars = root.add("scalars", ExportValue{});
    for (const auto& [k, v] : ev.scalars) scalars.add(field_name(k), export_scalar(v));
    std::vector<std::string> warnings = ev.warnings;

    root.add("modal", export_modal(result.modal, derivatives));
    root.add("weights", export_weights(c.weighting->signal_weights()));
    // The plant before and after Thm 2.6.1; the pipeline made the one the controller saw.
    const bool saw_block_diagonal = c.controller->needs_block_diagonal_plant();
    if (saw_block_diagonal) {
        root.add("plant", export_plant(c.weighting->generalized_plant(result.modal), derivatives));
        root.add("plant_bd", export_plant(result.plant, derivatives));
    } else {
        root.add("plant", export_plant(result.plant, derivatives));
        try {
            root.add("plant_bd", export_plant(block_diagonalize(result.plant), derivatives));
        } catch (const NumericalError& e) {
            warnings.push_back(fmt::format("plant_bd left out: block diagonalization failed [{}]: {}", e.condition(), e.what()));
        }
    }

    const std::vector<std::string> plant_states = state_labels(result.plant);
    std::vector<std::string> controller_states;
    if (ev.controller) {
        const StateSpace& K = *ev.controller;
        const bool paired = K.A.rows() == result.plant.states();
        for (Eigen::Index i = 0; i < K.A.rows(); ++i)
            controller_states.push_back(paired ? "K." + plant_states[static_cast<size_t>(i)] : fmt::format("xK{}", i + 1));
        ExportValue& k = add_state_space(root, "K", K.A, K.B, K.C, K.D, controller_states, result.plant.y_labels,
                                         result.plant.u_labels);
        k.add("plant", export_text(saw_block_diagonal ? "plant_bd" : "plant"));
    }
    if (ev.closed_loop) {
        const ClosedLoop& L = *ev.closed_loop;
        std::vector<std::string> states = plant_states;
        if (static_cast<Eigen::Index>(states.size() + controller_states.size()) == L.A.rows())
            states = concat(states, controller_states);
        else
            for (auto i = static_cast<Eigen::Index>(states.size()); i < L.A.rows(); ++i) states.push_back(fmt::format("xc{}", i + 1));
        add_state_space(root, "cl", L.A, L.B, L.C, L.D, states, result.plant.w_labels, result.plant.z_labels);
    }
    root.add("warnings", export_texts(warnings));
    return root;
}

ExportValue export_case(const Case& c, const Vec& x, bool derivatives) {
    EvaluationRequest request;  // as `flexloc eval`: gradient and the report scalars
    request.gradient = true;
    request.report = true;
    return export_evaluation(c, x, evaluate(c, x, request), derivatives);
}

// --- JSON ---------------------------------------------------------------------------------------

namespace {

nlohmann::ordered_json to_json(const ExportValue& v) {
    using json = nlohmann::ordered_json;  // fields in the export's order
    auto number = [](double d) { return std::isfinite(d) ? json(d) : json(nullptr); };
    auto matrix = [&](const Mat& m) {
        json rows = json::array();
        for (Eigen::Index i = 0; i < m.rows(); ++i) {
            json row = json::array();
            for (Eigen::Index j = 0; j < m.cols(); ++j) row.push_back(number(m(i, j)));
            rows.push_back(std::move(row));
        }
        return rows;
    };
    switch (v.kind) {
        case Kind::scalar: return number(v.scalar);
        case Kind::vector: {
            json a = json::array();
            for (Eigen::Index i = 0; i < v.vector.size(); ++i) a.push_back(number(v.vector[i]));
            return a;
        }
        case Kind::matrix: return matrix(v.matrix);
        case Kind::stack: {
            json a = json::array();
            for (const Mat& m : v.stack) a.push_back(matrix(m));
            return a;
        }
        case Kind::text: return v.text;
        case Kind::texts: return v.texts;
        case Kind::record: {
            json o = json::object();
            for (const ExportField& f : v.fields) o[f.name] = to_json(f.value);
            return o;
        }
        case Kind::records: {
            json a = json::array();
            for (const ExportValue& r : v.records) a.push_back(to_json(r));
            return a;
        }
    }
    return nullptr;
}

// --- MAT (matio) --------------------------------------------------------------------------------

#ifdef FLEXLOC_HAVE_MATIO

matvar_t* double_array(const char* name, std::vector<size_t> dims, const double* data) {
    static const double none = 0.0;
    return Mat_VarCreate(name, MAT_C_DOUBLE, MAT_T_DOUBLE, static_cast<int>(dims.size()), dims.data(),
                         const_cast<double*>(data ? data : &none), 0);
}

matvar_t* char_array(const char* name, const std::string& s) {
    size_t dims[2] = {s.empty() ? 0u : 1u, s.size()};
    static char none = 0;
    return Mat_VarCreate(name, MAT_C_CHAR, MAT_T_UTF8, 2, dims, s.empty() ? &none : const_cast<char*>(s.data()), 0);
}

matvar_t* to_mat(const char* name, const ExportValue& v);

matvar_t* cell_array(const char* name, std::vector<matvar_t*> cells) {
    size_t dims[2] = {1, cells.size()};
    // With no data matio allocates the element pointers; Mat_VarSetCell hands each element over.
    matvar_t* cell = Mat_VarCreate(name, MAT_C_CELL, MAT_T_CELL, 2, dims, nullptr, 0);
    for (size_t i = 0; i < cells.size(); ++i) {
        if (cell)
            Mat_VarSetCell(cell, static_cast<int>(i), cells[i]);  // returns the previous (empty) element
        else
            Mat_VarFree(cells[i]);
    }
    return cell;
}

matvar_t* to_mat(const char* name, const ExportValue& v) {
    switch (v.kind) {
        case Kind::scalar: return double_array(name, {1, 1}, &v.scalar);
        case Kind::vector: return double_array(name, {static_cast<size_t>(v.vector.size()), 1}, v.vector.data());
        case Kind::matrix:  // Eigen's default storage is column-major, as MAT files are
            return double_array(name, {static_cast<size_t>(v.matrix.rows()), static_cast<size_t>(v.matrix.cols())},
                                v.matrix.data());
        case Kind::stack: {
            const size_t r = v.stack.empty() ? 0 : static_cast<size_t>(v.stack[0].rows());
            const size_t c = v.stack.empty() ? 0 : static_cast<size_t>(v.stack[0].cols());
            std::vector<double> data;
            data.reserve(r * c * v.stack.size());
            for (const Mat& m : v.stack) data.insert(data.end(), m.data(), m.data() + m.size());
            return double_array(name, {r, c, v.stack.size()}, data.data());
        }
        case Kind::text: return char_array(name, v.text);
        case Kind::texts: {
            std::vector<matvar_t*> cells;
            for (const std::string& s : v.texts) cells.push_back(char_array(nullptr, s));
            return cell_array(name, std::move(cells));
        }
        case Kind::record: {
            std::vector<const char*> names;
            for (const ExportField& f : v.fields) names.push_back(f.name.c_str());
            names.push_back(nullptr);
            const size_t dims[2] = {1, 1};
            matvar_t* s = Mat_VarCreateStruct2(name, 2, dims, names.data());
            if (!s) return nullptr;
            for (const ExportField& f : v.fields) {
                matvar_t* field = to_mat(nullptr, f.value);
                if (!field) {
                    Mat_VarFree(s);
                    return nullptr;
                }
                Mat_VarSetStructFieldByName(s, f.name.c_str(), 0, field);  // returns the previous (empty) field
            }
            return s;
        }
        case Kind::records: {
            std::vector<matvar_t*> cells;
            for (const ExportValue& r : v.records) cells.push_back(to_mat(nullptr, r));
            return cell_array(name, std::move(cells));
        }
    }
    return nullptr;
}

void write_mat(const ExportValue& tree, const std::string& path) {
    mat_t* file = Mat_CreateVer(path.c_str(), "flexloc export (MATLAB 5.0 MAT-file)", MAT_FT_MAT5);
    if (!file) throw Error(fmt::format("export: cannot create {}", path));
    std::string failed;
    for (const ExportField& f : tree.fields) {
        matvar_t* var = to_mat(f.name.c_str(), f.value);
        if (!var || Mat_VarWrite(file, var, MAT_COMPRESSION_ZLIB) != 0) failed = f.name;
        if (var) Mat_VarFree(var);
        if (!failed.empty()) break;
    }
    Mat_Close(file);
    if (!failed.empty()) throw Error(fmt::format("export: cannot write variable '{}' to {}", failed, path));
}

#endif

}  // namespace

bool mat_export_available() {
#ifdef FLEXLOC_HAVE_MATIO
    return true;
#else
    return false;
#endif
}

std::string export_json(const ExportValue& tree) { return to_json(tree).dump(1) + "\n"; }

void write_export(const ExportValue& tree, const std::string& path) {
    const std::string ext = fs::path(path).extension().string();
    if (ext != ".mat" && ext != ".json")
        throw Error(fmt::format("export: '{}' must end in .mat (MATLAB/Octave/SciPy) or .json", path));
    if (ext == ".mat" && !mat_export_available())
        throw Error(fmt::format("export: {}: this flexloc was built without matio (Debian libmatio-dev), so it "
                                "cannot write MAT files; write .json instead or rebuild with libmatio-dev",
                                path));
    if (ext == ".json") {
        write_text_atomic(path, export_json(tree));
        return;
    }
#ifdef FLEXLOC_HAVE_MATIO
    // matio writes to a path: a temporary file and a rename, as write_text_atomic does for text.
    const std::string tmp = path + ".tmp";
    write_mat(tree, tmp);
    std::error_code ec;
    fs::rename(tmp, path, ec);
    if (ec) throw Error(fmt::format("export: cannot rename {} to {}: {}", tmp, path, ec.message()));
#endif
}

std::vector<std::string> write_run_exports(const Case& c, const std::string& dir, const Vec& x0, const Vec& x) {
    const char* ext = mat_export_available() ? ".mat" : ".json";
    std::vector<std::string> written;
    for (const auto& [name, point] : {std::pair{"start", &x0}, std::pair{"optimum", &x}}) {
        const std::string path = (fs::path(dir) / (std::string(name) + ext)).string();
        write_export(export_case(c, *point, false), path);
        written.push_back(path);
    }
    return written;
}

}  // namespace flexloc::engine
