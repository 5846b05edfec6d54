// One evaluation with gradient of a thesis case per controller, through the same pipeline as
// `flexloc eval` (structure -> weights -> block diagonalization -> controller -> H2^2 + gradient).
#include "engine/config.hpp"
#include "engine/pipeline.hpp"
#include "engine/plugin_host.hpp"

#include <benchmark/benchmark.h>

#include <memory>

extern "C" void openblas_set_num_threads(int) __attribute__((weak));

namespace {

using namespace flexloc;

engine::PluginHost& host() {
    static engine::PluginHost h(engine::PluginHost::default_directories("/proc/self/exe"));
    return h;
}

void evaluate_case(benchmark::State& state, const char* config_path, const char* controller) {
    if (openblas_set_num_threads) openblas_set_num_threads(1);
    engine::Config config = engine::Config::load(std::string(FLEXLOC_SOURCE_DIR) + "/" + config_path);
    config.apply_override(std::string("controller.plugin=") + controller);
    const engine::Case c = engine::load_case(config, host());
    EvaluationRequest request;
    request.gradient = true;
    for (auto _ : state) {
        engine::PipelineResult r = engine::evaluate(c, c.x0, request);
        benchmark::DoNotOptimize(r.evaluation.J);
    }
}

}  // namespace

BENCHMARK_CAPTURE(evaluate_case, beam_6_1_coprime_improved, "configs/thesis/beam_6_1.toml", "coprime_improved")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(evaluate_case, beam_6_1_coprime_exact, "configs/thesis/beam_6_1.toml", "coprime_exact")->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(evaluate_case, beam_6_1_coprime_hiramoto, "configs/thesis/beam_6_1.toml", "coprime_hiramoto")->Unit(benchmark::kMicrosecond);

BENCHMARK_MAIN();
