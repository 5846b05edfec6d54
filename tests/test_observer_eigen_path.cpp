// The observer closed loop's eigen-coordinate H2 path (core/h2_eigen.hpp, taken by
// evaluate_observer_closed_loop for block-diagonal plants) against its Schur-coordinate path on
// the thesis cases whose controllers close an observer loop: J and gradient side by side.
#include "core/h2_eigen.hpp"
#include "engine/process.hpp"
#include "flexloc/engine/config.hpp"
#include "flexloc/engine/pipeline.hpp"
#include "flexloc/engine/plugin_host.hpp"
#include "flexloc/control.hpp"

#include <gtest/gtest.h>

#include <limits>
#include <string>
#include <vector>

using namespace flexloc;

namespace {

const engine::PluginHost& host() {
    engine::tune_process();
    static const engine::PluginHost h({std::string(FLEXLOC_BINARY_DIR) + "/lib/flexloc/plugins"});
    return h;
}

struct BothPaths {
    engine::PipelineResult eigen, schur;
    long eigen_solves = 0;
};
BothPaths evaluate_both(const engine::Case& c, const Vec& x) {
    EvaluationRequest request;
    request.gradient = true;
    BothPaths r;
    {
        const control::detail::ObserverEigenPathFrom always(0);  // at every size, not only where it is faster
        const long before = control::detail::eigen_solves();
        r.eigen = engine::evaluate(c, x, request);
        r.eigen_solves = control::detail::eigen_solves() - before;
    }
    const control::detail::ObserverEigenPathFrom never(std::numeric_limits<long>::max());
    r.schur = engine::evaluate(c, x, request);
    return r;
}

// Measured (branch eigenh2): J and gradient agree to 2e-12 .. 3.5e-11 relative (the largest:
// beam_6_1_3_bandpass's J at x0, 3.5e-11; beam_pzt_6_3's gradient 7e-12, whose Schur path alone
// carries ~1e-10 relative noise, h2_block_triangular.cpp). Not yet the 1e-12 of issue 13; which
// path is nearer the exact value there is not established (no extended-precision reference).
void expect_same(const BothPaths& r, const std::string& what) {
    SCOPED_TRACE(what);
    const Evaluation &e = r.eigen.evaluation, &s = r.schur.evaluation;
    EXPECT_GT(r.eigen_solves, 0) << "the eigen path was not taken";
    EXPECT_NEAR(e.J, s.J, 1e-10 * std::abs(s.J));
    ASSERT_EQ(e.gradient.size(), s.gradient.size());
    EXPECT_LT((e.gradient - s.gradient).norm(), 1e-10 * s.gradient.norm());
    EXPECT_NEAR(e.stability_margin, s.stability_margin, 1e-9 * std::abs(s.stability_margin));
}

}  // namespace

TEST(ObserverEigenPath, AgreesWithTheSchurPathOnTheThesisCases) {
    // The observer-loop cases the eigen path takes at both points (the others fall back, see
    // FallsBackToTheSchurPath).
    const std::vector<std::string> configs = {
        "beam_6_1",     "beam_6_1_3_bandpass",      "beam_6_1_4_case2",        "beam_6_1_4_case3",
        "beam_6_1_fem", "beam_pzt_6_3",             "beam_pzt_6_3_constrained", "beam_pzt_6_3_unweighted",
        "plate_2pzt_6_5", "plate_6_2",              "plate_pzt_6_4",           "plate_pzt_6_4_coprime"};
    for (const std::string& name : configs) {
        const engine::Case c = engine::load_case(
            engine::Config::load(std::string(FLEXLOC_SOURCE_DIR) + "/configs/thesis/" + name + ".toml"), host());
        expect_same(evaluate_both(c, c.x0), name + " at x0");
        // A second point inside the bounds, between x0 and the upper bound.
        const Vec x = c.x0 + 0.3 * (c.bounds.upper - c.x0);
        expect_same(evaluate_both(c, x), name + " at x0 + 0.3 (upper - x0)");
    }
}

TEST(ObserverEigenPath, AgreesWithTheSchurPathOnLargerModalBeams) {
    // The Sec. 6.1 beam with more assumed modes (bench_scaling's beam_modal rows: 41 to 401 states).
    for (const int modes : {20, 50, 100, 200}) {
        engine::Config config = engine::Config::load(std::string(FLEXLOC_SOURCE_DIR) + "/configs/thesis/beam_6_1.toml");
        config.apply_override("structure.modes=" + std::to_string(modes));
        const engine::Case c = engine::load_case(config, host());
        expect_same(evaluate_both(c, c.x0), std::to_string(modes) + " modes");
    }
}

TEST(ObserverEigenPath, FallsBackToTheSchurPath) {
    // beam_6_1_4_case1 weights two disturbances with the same filter: a double eigenvalue of
    // A - B2 C_K that the update does not move, which the decomposition refuses (its basis is not
    // determined by the eigenvalues); the evaluation is then the Schur path's, bit for bit.
    const engine::Case c = engine::load_case(
        engine::Config::load(std::string(FLEXLOC_SOURCE_DIR) + "/configs/thesis/beam_6_1_4_case1.toml"), host());
    const BothPaths r = evaluate_both(c, c.x0);
    EXPECT_EQ(r.eigen_solves, 0);
    EXPECT_EQ(r.eigen.evaluation.J, r.schur.evaluation.J);
    EXPECT_EQ(r.eigen.evaluation.gradient, r.schur.evaluation.gradient);
}

// Which path is nearer the exact J: both against h2_squared of the assembled 2n-state closed loop,
// whose Gramians are refined in double-double (a reference independent of either block solver).
// Measured: plate_6_2 eigen 5.3e-15 / Schur 4.7e-13, beam 50 modes 5.3e-14 / 1.4e-13, 100 modes
// 5.3e-13 / 3.2e-13, beam_pzt_6_3 2.8e-15 / 1.7e-12; only beam_6_1_3_bandpass (21 states, below
// the default threshold) has the eigen path worse, 3.5e-11 / 6.4e-14. With the SSE2 secular sums
// and the threshold at 60 states (session 10): plate_6_2 6.1e-15 / 4.7e-13, 30 modes (61 states)
// 5.4e-13 / 3.4e-14, 50 modes 3.4e-13 / 1.4e-13, 100 modes 8.3e-13 / 3.2e-13. The bound 1e-11 is
// for the cases the default threshold sends to the eigen path; it is 12x the worst measured.
TEST(ObserverEigenPath, IsNearTheRefinedDenseReferenceWhereItIsTheDefault) {
    auto check = [](const engine::Case& c, const std::string& what) {
        SCOPED_TRACE(what);
        const BothPaths r = evaluate_both(c, c.x0);
        ASSERT_GE(r.schur.plant.states(), control::detail::observer_eigen_path_from());
        ASSERT_GT(r.eigen_solves, 0);
        const ClosedLoop& loop = *r.eigen.evaluation.closed_loop;
        const double reference = control::h2_squared(loop.A, loop.B, loop.C, {}, {}, {}).J;
        EXPECT_LT(std::abs(r.eigen.evaluation.J - reference), 1e-11 * reference);
    };
    check(engine::load_case(engine::Config::load(std::string(FLEXLOC_SOURCE_DIR) + "/configs/thesis/plate_6_2.toml"), host()),
          "plate_6_2");
    for (const int modes : {30, 50, 100}) {
        engine::Config config = engine::Config::load(std::string(FLEXLOC_SOURCE_DIR) + "/configs/thesis/beam_6_1.toml");
        config.apply_override("structure.modes=" + std::to_string(modes));
        check(engine::load_case(config, host()), std::to_string(modes) + " modes");
    }
}
