// Issue 13: how one evaluation grows with the structure. J + gradient (and J alone) through the
// whole pipeline (structure -> weights -> block diagonalization -> coprime_improved -> H2^2) for
//   - beam_modal (Sec. 6.1 beam, Table 6.2 weights) with N modes and P collocated point pairs,
//     N = 10, 20, 50, 100, 200 at P = 2 and P = 2, 4, 8, 16, 32 at N = 10;
//   - plate_fe (Sec. 6.2 plate, 50 modes) on k x k meshes, k = 8 ... 60.
// docs/performance.md fits the growth exponents from these (scripts/fit-scaling.py).
#include "flexloc/engine/config.hpp"
#include "flexloc/engine/pipeline.hpp"
#include "flexloc/engine/plugin_host.hpp"
#include "engine/process.hpp"
#include "core/h2_eigen.hpp"
#include "core/rank_update_eigen.hpp"
#include "core/schur_solvers.hpp"

#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include <limits>
#include <string>

namespace {

using namespace flexloc;

engine::PluginHost& host() {
    static engine::PluginHost h(engine::PluginHost::default_directories("/proc/self/exe"));
    return h;
}

// The beam of configs/thesis/beam_6_1.toml with `modes` assumed modes and `pairs` pairs spread
// over (0.05 L, 0.95 L) at positions that are no node of the low modes.
engine::Config beam_config(int modes, int pairs) {
    std::string text = fmt::format(R"([structure]
plugin = "beam_modal"
length = 1.0
EI = 1.0
rhoA = 1.0
modes = {}
damping = 0.001

[[disturbance]]
position = 0.35
weight = {{ num = [10.0], den = [0.03, 1.0] }}

[weights]
error = 1.0
control = 0.4
sensor_noise = 1.0e-5

[controller]
plugin = "coprime_improved"
alpha = 100.0
beta = 1.02

[optimizer]
plugin = "gradient_descent"
)",
                                   modes);
    for (int k = 0; k < pairs; ++k)
        text += fmt::format("\n[[actuator]]\nposition = {:.6f}\n", 0.05 + 0.9 * (k + 0.3137) / pairs);
    return engine::Config::parse(text, fmt::format("beam_modal_{}_modes_{}_pairs", modes, pairs));
}

void run(benchmark::State& state, const engine::Config& config, bool gradient) {
    engine::tune_process();
    const engine::Case c = engine::load_case(config, host());
    EvaluationRequest request;
    request.gradient = gradient;
    for (auto _ : state) {
        engine::PipelineResult r = engine::evaluate(c, c.x0, request);
        benchmark::DoNotOptimize(r.evaluation.J);
    }
    state.counters["plant_states"] = engine::evaluate(c, c.x0, request).plant.states();
}

// state.range(0) = modes, state.range(1) = pairs.
void BM_BeamModal(benchmark::State& state) {
    run(state, beam_config(static_cast<int>(state.range(0)), static_cast<int>(state.range(1))), true);
}
void BM_BeamModal_JOnly(benchmark::State& state) {
    run(state, beam_config(static_cast<int>(state.range(0)), static_cast<int>(state.range(1))), false);
}
// BM_BeamModal with the observer loop's eigen path at every size (h2_eigen.hpp): against
// BM_BeamModal below the threshold, the measurement that places it.
void BM_BeamModal_EigenPath(benchmark::State& state) {
    const control::detail::ObserverEigenPathFrom always(0);
    run(state, beam_config(static_cast<int>(state.range(0)), static_cast<int>(state.range(1))), true);
}

// state.range(0) = k: a k x k mesh of the Sec. 6.2 plate, 50 modes. The pair starts slightly off
// the configuration's point so that no mesh makes the plate's w_mn / w_nm pairs exactly repeated
// (bench_structures_fe does the same for 40 x 40).
void BM_PlateFe(benchmark::State& state) {
    engine::Config config = engine::Config::load(std::string(FLEXLOC_SOURCE_DIR) + "/configs/thesis/plate_6_2.toml");
    const long k = state.range(0);
    for (const std::string& o : {fmt::format("structure.elements_x={}", k), fmt::format("structure.elements_y={}", k),
                                 std::string("actuator[1].x=0.613"), std::string("actuator[1].y=1.571")})
        config.apply_override(o);
    run(state, config, true);
}

// The observer loop's block F = A - B2 C_K of beam_modal (`modes`, 2 pairs) at x0, and A's block
// starts: the eigen-decomposition alone (RankUpdateEigen) against the Schur form it replaces.
struct ObserverBlock {
    Mat A, U, Vt, F;
    std::vector<Eigen::Index> starts;
};
ObserverBlock observer_block(int modes) {
    const engine::Case c = engine::load_case(beam_config(modes, 2), host());
    const engine::PipelineResult r = [&] {
        const control::detail::ObserverEigenPathFrom never(std::numeric_limits<long>::max());  // only the decompositions timed below
        return engine::evaluate(c, c.x0, EvaluationRequest{});
    }();
    ObserverBlock b;
    b.A = r.plant.A.value;
    b.U = -r.plant.B2.value;
    b.Vt = r.evaluation.controller->C;
    b.F = b.A + b.U * b.Vt;
    for (const ModalBlock& block : r.plant.blocks) b.starts.push_back(block.offset);
    b.starts.push_back(b.A.rows());
    return b;
}
void BM_ObserverBlockEigen(benchmark::State& state) {
    engine::tune_process();
    const ObserverBlock b = observer_block(static_cast<int>(state.range(0)));
    control::detail::RankUpdateEigen eig;
    for (auto _ : state) {
        const bool ok = eig.decompose(b.A, b.starts, b.U, b.Vt);
        if (!ok) state.SkipWithError(eig.failure());
        benchmark::DoNotOptimize(eig.values().data());
    }
    state.counters["sweeps"] = eig.sweeps();
    state.counters["condition"] = eig.condition();
    state.counters["residual"] = eig.residual();
}
void BM_ObserverBlockSchur(benchmark::State& state) {
    engine::tune_process();
    const ObserverBlock b = observer_block(static_cast<int>(state.range(0)));
    control::detail::SchurFactor schur;
    for (auto _ : state) {
        schur.factor(b.F, "bench");
        benchmark::DoNotOptimize(schur.schur.data());
    }
}

}  // namespace

BENCHMARK(BM_ObserverBlockEigen)->Arg(10)->Arg(20)->Arg(50)->Arg(100)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ObserverBlockSchur)->Arg(10)->Arg(20)->Arg(50)->Arg(100)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_BeamModal)->ArgsProduct({{10, 20, 50, 100, 200}, {2}})->Unit(benchmark::kMillisecond);
BENCHMARK(BM_BeamModal)->ArgsProduct({{10}, {4, 8, 16, 32}})->Unit(benchmark::kMillisecond);
BENCHMARK(BM_BeamModal_JOnly)->ArgsProduct({{10, 100}, {2}})->Unit(benchmark::kMillisecond);
BENCHMARK(BM_BeamModal_JOnly)->ArgsProduct({{10}, {16}})->Unit(benchmark::kMillisecond);
BENCHMARK(BM_BeamModal)->ArgsProduct({{30, 40}, {2}})->Unit(benchmark::kMillisecond);
BENCHMARK(BM_BeamModal_EigenPath)->ArgsProduct({{10, 20, 30, 40, 50}, {2}})->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PlateFe)->DenseRange(8, 16, 4)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PlateFe)->Arg(24)->Arg(32)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_PlateFe)->Arg(40)->Arg(50)->Arg(60)->Unit(benchmark::kMillisecond)->Iterations(1);

BENCHMARK_MAIN();
