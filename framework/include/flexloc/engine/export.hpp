// flexloc engine: the state-space export of one design point (`flexloc export`, run's start/optimum
// files, the Python module's plant()/closed_loop()): the modal plant, the weights, the generalized
// plant before and after block diagonalization (Thm 2.6.1), the controller, the closed loop
// (4.75)-(4.76), J, its gradient and the objective's scalars, with the labels of every input,
// output and state. One in-memory tree, written as a MAT file (MATLAB v5, through matio) or JSON.
#pragma once

#include "flexloc/engine/pipeline.hpp"

#include <string>
#include <vector>

namespace flexloc::engine {

struct ExportField;

/// One value of the export tree. MAT: a double scalar, a column vector, a matrix, a
/// rows x cols x n array (`stack`: one matrix per design variable, d/dx_k in (:, :, k)), a char
/// array, a cell array of char arrays (`texts`), a struct (`record`) or a cell array of structs
/// (`records`). JSON: a number (null for NaN), a list, a list of rows, a list of matrices, a
/// string, a list of strings, an object, a list of objects.
struct ExportValue {
    enum class Kind { scalar, vector, matrix, stack, text, texts, record, records };
    Kind kind = Kind::record;
    double scalar = 0.0;
    Vec vector;
    Mat matrix;
    std::vector<Mat> stack;
    std::string text;
    std::vector<std::string> texts;
    std::vector<ExportField> fields;    ///< record
    std::vector<ExportValue> records;   ///< records (each of kind record)

    /// The field `name` of a record (Error when absent).
    const ExportValue& at(const std::string& name) const;
    bool has(const std::string& name) const;
    /// Appends a field to a record; `name` must be a MATLAB identifier.
    ExportValue& add(const std::string& name, ExportValue value);
};

struct ExportField {
    std::string name;
    ExportValue value;
};

ExportValue export_scalar(double v);
ExportValue export_vector(const Vec& v);
ExportValue export_matrix(const Mat& m);
ExportValue export_text(std::string s);
ExportValue export_texts(std::vector<std::string> s);

/// The generalized plant as a record: A, B1, B2, C1, C2, D11, D12, D21, D22, the stacked
/// B = [B1 B2], C = [C1; C2], D = [D11 D12; D21 D22] (for ss(A, B, C, D)), the labels, and with
/// `derivatives` dA, dB1, ... (stacks over the design variables).
ExportValue export_plant(const GeneralizedPlant& plant, bool derivatives);

/// The modal plant as a record: omega, zeta, the participation matrices and their labels
/// (with `derivatives`, d_omega as N x n and the matrices' stacks).
ExportValue export_modal(const ModalPlant& modal, bool derivatives);

/// Everything at x (see the file comment). Evaluates with the request `flexloc eval` uses
/// (gradient and report), so J and the gradient are the same bits as `flexloc eval --json`.
/// `plant_bd` is the block-diagonalized plant (left out with a warning when that fails for a
/// controller that does not need it); `K` and `cl` are there when the controller designs one.
ExportValue export_case(const Case& c, const Vec& x, bool derivatives);
/// The same from an evaluation already made at x (by export_case's request).
ExportValue export_evaluation(const Case& c, const Vec& x, const PipelineResult& result, bool derivatives);

/// True when the build has matio (MAT files); otherwise only JSON can be written.
bool mat_export_available();

/// Writes the tree by the file's extension: ".mat" (MATLAB v5, one variable per top-level
/// field) or ".json" (one object). Written to a temporary file and renamed. Throws Error for
/// another extension, for ".mat" without matio, or when the file cannot be written.
void write_export(const ExportValue& tree, const std::string& path);

/// `flexloc run`'s exports of its start point and its optimum: DIR/start.mat and DIR/optimum.mat
/// (start.json and optimum.json when built without matio). Returns the paths written.
std::vector<std::string> write_run_exports(const Case& c, const std::string& dir, const Vec& x0, const Vec& x);

/// The JSON text of a tree (what write_export writes for ".json").
std::string export_json(const ExportValue& tree);

}  // namespace flexloc::engine
