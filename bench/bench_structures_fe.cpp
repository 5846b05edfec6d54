// Finite-element structures (issue 3): the modal plant with its gradient and one whole
// evaluation (J + gradient through the pipeline) for plate_6_2 (7 x 7 base mesh, ~200 free DOFs,
// 50 modes) and a 40 x 40 plate (~5000 DOFs, 50 modes), dense against sparse eigen path.
#include "flexloc/engine/config.hpp"
#include "flexloc/engine/pipeline.hpp"
#include "flexloc/engine/plugin_host.hpp"
#include "engine/process.hpp"

#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include <string>
#include <vector>

namespace {

using namespace flexloc;

engine::PluginHost& host() {
    static engine::PluginHost h(engine::PluginHost::default_directories("/proc/self/exe"));
    return h;
}

engine::Case load(const std::vector<std::string>& overrides) {
    engine::tune_process();
    engine::Config config = engine::Config::load(std::string(FLEXLOC_SOURCE_DIR) + "/configs/thesis/plate_6_2.toml");
    for (const std::string& o : overrides) config.apply_override(o);
    return engine::load_case(config, host());
}

// The 40 x 40 mesh puts 0.6, 1.2, 1.56, 1.92 on its uniform grid, which makes the mesh symmetric
// and the w_mn / w_nm pairs exactly repeated: start the pair slightly off it.
const std::vector<std::string> kFine = {"structure.elements_x=40", "structure.elements_y=40", "actuator[1].x=0.613",
                                        "actuator[1].y=1.571"};

void modal_plant(benchmark::State& state, std::vector<std::string> overrides) {
    const engine::Case c = load(overrides);
    for (auto _ : state) {
        ModalPlant p = c.structure->modal_plant(c.x0, true);
        benchmark::DoNotOptimize(p.omega.value(0));
    }
}

void evaluation(benchmark::State& state, std::vector<std::string> overrides) {
    const engine::Case c = load(overrides);
    EvaluationRequest request;
    request.gradient = true;
    for (auto _ : state) {
        engine::PipelineResult r = engine::evaluate(c, c.x0, request);
        benchmark::DoNotOptimize(r.evaluation.J);
    }
}

std::vector<std::string> with(std::vector<std::string> a, const std::string& b) {
    a.push_back(b);
    return a;
}

}  // namespace

BENCHMARK_CAPTURE(modal_plant, plate_6_2_sparse, std::vector<std::string>{"structure.eigen_solver=\"sparse\""})->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(modal_plant, plate_6_2_dense, std::vector<std::string>{"structure.eigen_solver=\"dense\""})->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(evaluation, plate_6_2_sparse, std::vector<std::string>{"structure.eigen_solver=\"sparse\""})->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(evaluation, plate_6_2_dense, std::vector<std::string>{"structure.eigen_solver=\"dense\""})->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(modal_plant, plate_40x40_sparse, with(kFine, "structure.eigen_solver=\"sparse\""))->Unit(benchmark::kMillisecond)->Iterations(2);
BENCHMARK_CAPTURE(evaluation, plate_40x40_sparse, with(kFine, "structure.eigen_solver=\"sparse\""))->Unit(benchmark::kMillisecond)->Iterations(2);
// Where the automatic choice switches (dense_limit): both paths on the k x k meshes of BM_PlateFe
// (free DOFs: 8: 250, 10: 340, 12: 480, 14: 688, 16: 882).
static std::vector<std::string> mesh(int k, const char* path) {
    return {fmt::format("structure.elements_x={}", k), fmt::format("structure.elements_y={}", k), "actuator[1].x=0.613",
            "actuator[1].y=1.571", fmt::format("structure.eigen_solver=\"{}\"", path)};
}
BENCHMARK_CAPTURE(modal_plant, plate_8x8_dense, mesh(8, "dense"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(modal_plant, plate_8x8_sparse, mesh(8, "sparse"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(modal_plant, plate_10x10_dense, mesh(10, "dense"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(modal_plant, plate_10x10_sparse, mesh(10, "sparse"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(modal_plant, plate_12x12_dense, mesh(12, "dense"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(modal_plant, plate_12x12_sparse, mesh(12, "sparse"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(modal_plant, plate_14x14_dense, mesh(14, "dense"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(modal_plant, plate_14x14_sparse, mesh(14, "sparse"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(modal_plant, plate_16x16_dense, mesh(16, "dense"))->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(modal_plant, plate_16x16_sparse, mesh(16, "sparse"))->Unit(benchmark::kMillisecond);
// The dense path on ~5000 DOFs (a full 5000 x 5000 generalized eigenproblem) takes minutes: run
// it with --benchmark_filter=dense_40 when wanted.
BENCHMARK_CAPTURE(modal_plant, plate_40x40_dense_40, with(kFine, "structure.eigen_solver=\"dense\""))->Unit(benchmark::kMillisecond)->Iterations(1);

BENCHMARK_MAIN();
