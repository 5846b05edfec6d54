// One evaluation with gradient per H-infinity / MNRD controller on the Sec. 6.1 beam, through
// the same pipeline as `flexloc eval`. low_authority_hinf should be >= 3x faster than hinf_exact
// (the point of the diagonal AREs). hinf_exact runs with sensor noise 1e-4: at the 1e-5 of
// Table 6.2 its closed loop at the start point has a pole at about -5e-5 that the framework's
// stability check (100 eps ||A_c||_F) rejects (see plugins/controllers/hinf_exact/README.md).
#include "engine/config.hpp"
#include "engine/pipeline.hpp"
#include "engine/plugin_host.hpp"

#include <benchmark/benchmark.h>

#include <memory>
#include <string>

extern "C" void openblas_set_num_threads(int) __attribute__((weak));

namespace {

using namespace flexloc;

engine::PluginHost& host() {
    static engine::PluginHost h(engine::PluginHost::default_directories("/proc/self/exe"));
    return h;
}

void evaluate_case(benchmark::State& state, const char* config_path, const char* override_setting) {
    if (openblas_set_num_threads) openblas_set_num_threads(1);
    engine::Config config = engine::Config::load(std::string(FLEXLOC_SOURCE_DIR) + "/" + config_path);
    if (override_setting[0]) config.apply_override(override_setting);
    const engine::Case c = engine::load_case(config, host());
    EvaluationRequest request;
    request.gradient = true;
    for (auto _ : state) {
        engine::PipelineResult r = engine::evaluate(c, c.x0, request);
        benchmark::DoNotOptimize(r.evaluation.J);
    }
}

}  // namespace

BENCHMARK_CAPTURE(evaluate_case, beam_6_1_low_authority_hinf, "configs/thesis/beam_6_1_lowauth.toml", "")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(evaluate_case, beam_6_1_low_authority_hinf_noise_1e-4, "configs/thesis/beam_6_1_lowauth.toml", "weights.sensor_noise=1e-4")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(evaluate_case, beam_6_1_hinf_exact_noise_1e-4, "configs/thesis/beam_6_1_hinf.toml", "weights.sensor_noise=1e-4")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(evaluate_case, beam_6_1_mnrd_h2, "configs/thesis/beam_6_1_mnrd.toml", "")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(evaluate_case, beam_6_1_mnrd_hinf, "configs/thesis/beam_6_1_mnrd.toml", "controller.objective=hinf")->Unit(benchmark::kMicrosecond);

BENCHMARK_MAIN();
