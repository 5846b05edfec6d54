// flexloc simulate: closed-loop impulse responses (Figs. 6.13-6.16) and frequency responses at the
// start placement and, from a run directory, at the optimal one.
//
// Impulse responses are those of the generalized plant's closed loop (4.75): a unit impulse in
// each disturbance input d_j of w (which already passes through W_dist), observed at z: the
// control efforts u and the performance outputs (static weights divided out). They are sampled
// exactly: x_{k+1} = expm(A_c dt) x_k, x_0 = B_c e_j, z_k = C_c x_k (no integration error).
#include "cli/studies.hpp"

#include "engine/files.hpp"

#include "flexloc/engine/config.hpp"
#include "flexloc/engine/pipeline.hpp"
#include "flexloc/engine/plugin_host.hpp"
#include "engine/sweep.hpp"

#include "flexloc/errors.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <unsupported/Eigen/MatrixFunctions>
#include <fmt/format.h>

#include <functional>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <complex>
#include <filesystem>
#include <fstream>
#include <iostream>

namespace flexloc::cli {

namespace fs = std::filesystem;
using nlohmann::json;
using Complex = std::complex<double>;
using CMat = Eigen::MatrixXcd;

namespace {

std::string column_label(std::string s) {
    for (char& ch : s)
        if (ch == ',' || ch == '"' || ch == ' ') ch = '_';
    return s;
}

Complex evaluate_tf(const TransferFunction& tf, Complex s) {
    auto poly = [&](const std::vector<double>& p) {
        Complex v = 0.0;
        for (double c : p) v = v * s + c;  // coefficients from the highest power down
        return v;
    };
    return poly(tf.num) / poly(tf.den);
}

double max_singular_value(const Mat& A, const Mat& B, const Mat& C, const Mat& D, double omega) {
    const int n = static_cast<int>(A.rows());
    const CMat shifted = Complex(0.0, omega) * CMat::Identity(n, n) - A.cast<Complex>();
    const CMat G = C.cast<Complex>() * shifted.partialPivLu().solve(B.cast<Complex>()) + D.cast<Complex>();
    return Eigen::JacobiSVD<CMat>(G).singularValues()(0);
}

struct Placement {
    std::string name;
    Vec x;
};

}  // namespace

int cmd_simulate(const Options& opt, const StudyOptions& sopt) {
    // CONFIG or RUN_DIR: a run directory carries its resolved config and both placements.
    std::string config_path = opt.config;
    std::vector<Placement> placements;
    json run_result;
    if (!fs::exists(opt.config))
        throw Error(fmt::format("simulate: {} does not exist (give a case file or a run directory of flexloc run)", opt.config));
    const bool from_run = fs::is_directory(opt.config);
    if (from_run) {
        const fs::path run = opt.config;
        if (!fs::exists(run / "config.toml") || !fs::exists(run / "result.json"))
            throw Error(fmt::format("simulate: {} is not a run directory (needs config.toml and result.json from flexloc run)",
                                    run.string()));
        require_complete_results(run, "simulate");
        std::ifstream in(run / "result.json");
        try {
            run_result = json::parse(in);
        } catch (const std::exception& e) {
            throw Error(fmt::format("simulate: {}/result.json is unreadable: {}", run.string(), e.what()));
        }
        config_path = (run / "config.toml").string();
    }
    const engine::PluginHost host(engine::PluginHost::default_directories(opt.executable));
    engine::Config config = engine::Config::load(config_path);
    for (const std::string& o : opt.overrides) config.apply_override(o);
    const engine::Case c = engine::load_case(config, host);
    const SignalWeights channel_weights = c.weighting->signal_weights();
    auto vec = [&](const json& j, const char* key) {
        if (!j.contains(key) || !j[key].is_array() || j[key].size() != c.variables.size())
            throw Error(fmt::format("simulate: result.json has no usable '{}' ({} values expected)", key, c.variables.size()));
        std::vector<double> v = j[key].get<std::vector<double>>();
        return Vec(Eigen::Map<Vec>(v.data(), static_cast<Eigen::Index>(v.size())));
    };
    if (!opt.x.empty()) {
        placements.push_back({"given", c.parse_design(opt.x)});
    } else if (from_run) {
        placements.push_back({"start", vec(run_result, "x0")});
        placements.push_back({"optimal", vec(run_result, "x")});
    } else {
        placements.push_back({"start", c.x0});
    }
    const fs::path dir = opt.output.empty() ? (from_run ? fs::path(opt.config) / "simulate"
                                                        : fs::path("out") / (fs::path(opt.config).stem().string() + "-simulate"))
                                            : fs::path(opt.output);
    engine::ResultDirectory status(dir, "simulate", config.resolved_toml());

    std::string impulse_csv, frequency_csv;
    json summary{{"config", config_path}, {"variables", c.variables}, {"placements", json::array()}};
    // Every placement first: one time grid for all, so start and optimum are drawn over the same horizon.
    std::vector<engine::PipelineResult> results;
    double fastest = 0.0, slowest_decay = INFINITY;
    for (const Placement& p : placements) {
        EvaluationRequest request;
        request.gradient = false;
        results.push_back(engine::evaluate(c, p.x, request));
        if (!results.back().evaluation.closed_loop)
            throw Error(fmt::format("simulate: controller {} reports no closed loop", c.controller_plugin));
        for (const Complex& l : results.back().evaluation.closed_loop->A.eigenvalues()) {
            fastest = std::max(fastest, std::abs(l));
            slowest_decay = std::min(slowest_decay, -l.real());
        }
    }
    if (!(slowest_decay > 0.0))
        throw NumericalError("closed_loop_unstable", fmt::format("simulate: the closed loop has a pole with Re(lambda) = {:.6g} >= 0: no impulse response "
                                         "decays (check `flexloc eval` for the stability margin)", -slowest_decay));
    // Default horizon: until the envelope of the slowest closed-loop pole has fallen to 1 % of its
    // peak (lightly damped structures need minutes, not a fixed 10 s). Only a near-marginal pole is capped.
    constexpr double kMaxDuration = 1e5;
    double duration = sopt.duration;
    std::string horizon_note;
    bool capped = false;
    if (duration <= 0) {
        duration = std::log(100.0) / slowest_decay;
        capped = duration > kMaxDuration;
        duration = std::min(duration, kMaxDuration);
    }
    // Samples: 8 per period of the fastest closed-loop mode, within [200, 50000] (exact discretization:
    // a coarser grid still gives exact values at the sample times; fast controller poles rarely show).
    constexpr int kMaxSamples = 50000;
    int samples = sopt.samples;
    if (samples <= 0) samples = static_cast<int>(std::clamp(duration * fastest * 8 / (2 * M_PI), 200.0, static_cast<double>(kMaxSamples)));
    double dt = duration / (samples - 1);
    std::vector<Mat> responses;  // per placement: samples x columns
    std::vector<std::function<Mat(double, int)>> impulse(placements.size());  // (dt, samples) -> response

    for (size_t pi = 0; pi < placements.size(); ++pi) {
        const Placement& p = placements[pi];
        const engine::PipelineResult& r = results[pi];
        const ClosedLoop& cl = *r.evaluation.closed_loop;
        const GeneralizedPlant& g = r.plant;
        const int ny = static_cast<int>(g.C2.value.rows()), nu = static_cast<int>(g.B2.value.cols());
        const int nd = static_cast<int>(g.B1.value.cols()) - ny;  // w = [d; n]
        const int nz = static_cast<int>(cl.C.rows());


        // z holds W_in u and W_er e. A static weight is divided out, so the columns are the control
        // effort u and the outputs e themselves (Figs. 6.13-6.16); a dynamic weight stays in and
        // the column says so (Wu_, Wz_).
        std::vector<double> unweight(static_cast<size_t>(nz), 1.0);
        std::vector<bool> weighted(static_cast<size_t>(nz), false);
        for (int i = 0; i < nz; ++i) {
            const std::vector<TransferFunction>& ws = i < nu ? channel_weights.control : channel_weights.error;
            const size_t k = static_cast<size_t>(i < nu ? i : i - nu);
            if (k >= ws.size()) continue;
            const TransferFunction& w = ws[k];
            if (w.num.size() == 1 && w.den.size() == 1 && w.num[0] != 0.0)
                unweight[static_cast<size_t>(i)] = w.den[0] / w.num[0];
            else
                weighted[static_cast<size_t>(i)] = true;
        }
        std::vector<std::string> columns;
        for (int j = 0; j < nd; ++j)
            for (int i = 0; i < nz; ++i) {
                const std::string zl = column_label(i < static_cast<int>(g.z_labels.size()) ? g.z_labels[i] : fmt::format("z{}", i + 1));
                const std::string prefix = std::string(weighted[static_cast<size_t>(i)] ? "W" : "") + (i < nu ? "u_" : "z_");
                const std::string from = nd > 1 ? "@" + column_label(g.w_labels[j]) : "";
                columns.push_back(prefix + (i < nu ? zl.substr(2, zl.size() - 3) : zl) + from);  // u(pair1) -> u_pair1
            }
        if (impulse_csv.empty()) impulse_csv = fmt::format("placement,t,{}\n", fmt::join(columns, ","));
        impulse[pi] = [&cl, nd, nz, unweight](double step_s, int count) {
            const Mat step = (cl.A * step_s).exp();
            Mat response(count, nz * nd);  // one row per sample, columns as in the CSV header
            Mat x = cl.B.leftCols(nd);
            for (int k = 0; k < count; ++k) {
                const Mat z = cl.C * x;  // nz x nd
                for (int j = 0; j < nd; ++j)
                    for (int i = 0; i < nz; ++i) response(k, j * nz + i) = z(i, j) * unweight[static_cast<size_t>(i)];
                x = step * x;
            }
            return response;
        };
        responses.push_back(impulse[pi](dt, samples));

        // Frequency responses from d to the weighted performance outputs: open loop (u = 0)
        // against closed loop, largest singular value.
        const int ne = nz - nu;
        const Mat Bd = g.B1.value.leftCols(nd), Ce = g.C1.value.bottomRows(ne), De = g.D11.value.bottomLeftCorner(ne, nd);
        const Mat Bcd = cl.B.leftCols(nd), Cce = cl.C.bottomRows(ne), Dce = cl.D.bottomLeftCorner(ne, nd);
        std::vector<std::pair<std::string, TransferFunction>> weights;
        for (size_t i = 0; i < channel_weights.disturbance.size(); ++i)
            weights.push_back({fmt::format("W_dist{}", i + 1), channel_weights.disturbance[i]});
        if (!channel_weights.error.empty()) weights.push_back({"W_er", channel_weights.error[0]});
        if (!channel_weights.control.empty()) weights.push_back({"W_in", channel_weights.control[0]});
        if (!channel_weights.sensor_noise.empty()) weights.push_back({"W_sn", channel_weights.sensor_noise[0]});
        if (frequency_csv.empty()) {
            frequency_csv = "placement,omega,open_loop,closed_loop";
            for (const auto& w : weights) frequency_csv += fmt::format(",{}", w.first);
            frequency_csv += "\n";
        }
        constexpr int kFrequencies = 800;
        for (int k = 0; k < kFrequencies; ++k) {
            const double omega = std::pow(10.0, -1.0 + 5.0 * k / (kFrequencies - 1));
            frequency_csv += fmt::format("{},{},{},{}", p.name, engine::format_number(omega),
                                         engine::format_number(max_singular_value(g.A.value, Bd, Ce, De, omega)),
                                         engine::format_number(max_singular_value(cl.A, Bcd, Cce, Dce, omega)));
            for (const auto& w : weights) frequency_csv += fmt::format(",{}", engine::format_number(std::abs(evaluate_tf(w.second, Complex(0, omega)))));
            frequency_csv += "\n";
        }
        summary["placements"].push_back({{"name", p.name}, {"x", std::vector<double>(p.x.data(), p.x.data() + p.x.size())},
                                         {"J", r.evaluation.J}, {"closed_loop_stable", r.evaluation.closed_loop_stable},
                                         {"duration_s", duration}, {"samples", samples}, {"dt_s", dt}});
    }
    // A pole that barely shows in the outputs (a mode the pairs hardly see) need not set the plotted
    // horizon: end 10 % after the last sample where any response is above 1 % of its peak.
    int shown = samples;
    if (sopt.duration <= 0) {
        int last = 0;
        for (const Mat& r : responses)
            for (Eigen::Index col = 0; col < r.cols(); ++col) {
                const double peak = r.col(col).cwiseAbs().maxCoeff();
                for (Eigen::Index k = r.rows() - 1; k > last; --k)
                    if (std::abs(r(k, col)) > 0.01 * peak) {
                        last = static_cast<int>(k);
                        break;
                    }
            }
        shown = std::min(samples, std::max(200, static_cast<int>(1.1 * last) + 1));
        const bool trimmed = shown < samples;
        const double last_s = last * dt;
        if (trimmed && sopt.samples <= 0) {
            // Recompute the shown horizon finely: 8 samples per period of the fastest pole, up to 50000.
            const double shown_s = (shown - 1) * dt;
            shown = static_cast<int>(std::clamp(shown_s * fastest * 8 / (2 * M_PI), 200.0, static_cast<double>(kMaxSamples)));
            dt = shown_s / (shown - 1);
            for (size_t pi = 0; pi < placements.size(); ++pi) responses[pi] = impulse[pi](dt, shown);
        }
        const std::string pole = fmt::format("the slowest closed-loop pole, Re = {:.4g} 1/s, decays to 1 % in {:.4g} s{}", -slowest_decay,
                                             std::log(100.0) / slowest_decay, capped ? fmt::format(", capped at {:.3g} s", kMaxDuration) : "");
        horizon_note = trimmed ? fmt::format("horizon {:.4g} s: every response is below 1 % of its peak after {:.4g} s ({}; "
                                             "--duration to change)", (shown - 1) * dt, last_s, pole)
                               : fmt::format("horizon {:.4g} s: {} (--duration to change)", (shown - 1) * dt, pole);
    }
    for (size_t pi = 0; pi < placements.size(); ++pi) {
        for (int k = 0; k < shown; ++k) {
            impulse_csv += fmt::format("{},{}", placements[pi].name, engine::format_number(k * dt));
            for (Eigen::Index col = 0; col < responses[pi].cols(); ++col)
                impulse_csv += fmt::format(",{}", engine::format_number(responses[pi](k, col)));
            impulse_csv += "\n";
        }
        summary["placements"][pi]["samples"] = shown;
        summary["placements"][pi]["duration_s"] = (shown - 1) * dt;
        summary["placements"][pi]["dt_s"] = dt;
    }
    summary["horizon"] = horizon_note;
    if (!horizon_note.empty() && !opt.json) fmt::print("{}\n", horizon_note);
    engine::write_text_atomic(dir / "impulse.csv", impulse_csv);
    engine::write_text_atomic(dir / "config.toml", config.resolved_toml());
    engine::write_text_atomic(dir / "frequency.csv", frequency_csv);
    engine::write_text_atomic(dir / "simulate.json", summary.dump(2) + "\n");
    status.complete();
    if (opt.json) {
        std::cout << summary.dump(2) << "\n";
    } else {
        for (const json& p : summary["placements"])
            fmt::print("{}: x = {}, J = {:.9g}, {} samples over {:.3g} s\n", p["name"].get<std::string>(), p["x"].dump(),
                       p["J"].get<double>(), p["samples"].get<int>(), p["duration_s"].get<double>());
        fmt::print("results in {}\n", dir.string());
    }
    if (!sopt.no_plots) draw_plots(opt.executable, dir.string());
    return 0;
}

}  // namespace flexloc::cli
