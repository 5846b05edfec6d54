// Improved coprime controller: diagonal vs exact AREs, every derivative against finite differences.
#include "coprime.hpp"
#include "finite_difference.hpp"
#include "synthetic_plant.hpp"

#include "flexloc/engine/config.hpp"
#include "flexloc/engine/pipeline.hpp"
#include "flexloc/engine/plugin_host.hpp"
#include "flexloc/control.hpp"
#include "flexloc/errors.hpp"
#include "flexloc/modal.hpp"
#include "flexloc/weights.hpp"

#include <gtest/gtest.h>

#include <utility>

using namespace flexloc;
using test_support::fd_relative_error;
using test_support::scalar;

namespace {

SignalWeights weights() {
    SignalWeights w;
    w.disturbance = {TransferFunction{{10.0}, {0.03, 1.0}}};
    w.sensor_noise.assign(2, TransferFunction{{1e-3}, {1.0}});
    w.error.assign(3, TransferFunction{{1.0}, {1.0}});
    w.control.assign(2, TransferFunction{{0.4}, {1.0}});
    return w;
}

GeneralizedPlant plant_at(const Vec& x, bool derivatives, double zeta = 0.01) {
    return block_diagonalize(
        TransferFunctionWeighting(weights()).generalized_plant(test_support::synthetic_modal_plant(x, derivatives, 4, zeta)));
}

const Vec x0 = (Vec(2) << 0.3, 0.8).finished();
const coprime::Parameters params{5.0, 1.05};

}  // namespace

TEST(DiagonalAre, SolvesTheScalarQuadratics) {
    const GeneralizedPlant g = plant_at(x0, false);
    const coprime::AreSolutions are = coprime::diagonal_ares(g, params.alpha);
    const Vec lc = diagonal_gramian(g, g.B2, true).value, lo = diagonal_gramian(g, g.C2, false).value;
    const double a2 = params.alpha * params.alpha;
    for (int i = 0; i < g.states(); ++i) {
        const double s = are.S.value(i, i), t = are.T.value(i, i);
        if (lc[i] > 0) {
            EXPECT_NEAR(s * s * a2 * lc[i] + s - lo[i], 0.0, 1e-12 * std::max(1.0, lo[i]));  // Thm 4.2.4
        }
        EXPECT_NEAR(t * t * lo[i] + t - a2 * lc[i], 0.0, 1e-12 * std::max(1.0, a2 * lc[i]));
        EXPECT_GE(s, 0.0);
        EXPECT_GE(t, 0.0);
    }
}

TEST(DiagonalAre, ApproachesTheExactSolutionAsDampingVanishes) {
    // The diagonal solution neglects off-diagonal Gramian terms of order zeta: its error on the
    // physical modes must shrink with zeta.
    auto error = [](double zeta) {
        const GeneralizedPlant g = plant_at(x0, false, zeta);
        const Vec d = coprime::diagonal_ares(g, params.alpha).S.value.diagonal();
        const Vec e = coprime::exact_ares(g, params.alpha).S.value.diagonal();
        return ((d - e).head(g.physical_states).cwiseQuotient(e.head(g.physical_states))).cwiseAbs().maxCoeff();
    };
    const double e1 = error(0.01), e2 = error(0.001);
    EXPECT_LT(e2, e1);
    EXPECT_LT(e2, 0.05);
}

TEST(ExactAre, SolvesBothRiccatiEquations) {
    const GeneralizedPlant g = plant_at(x0, false);
    const coprime::AreSolutions are = coprime::exact_ares(g, params.alpha);
    const Mat& A = g.A.value;
    const Mat G = params.alpha * params.alpha * g.B2.value * g.B2.value.transpose();
    const Mat Q = g.C2.value.transpose() * g.C2.value;
    const Mat& S = are.S.value;
    const Mat& T = are.T.value;
    EXPECT_LT((A.transpose() * S + S * A - S * G * S + Q).norm(), 1e-8 * Q.norm());  // (4.9)
    EXPECT_LT((A * T + T * A.transpose() - T * Q * T + G).norm(), 1e-8 * G.norm());  // (4.10)
}

TEST(ExactAre, ControlClosedLoopIsTheFactorOfTheObserversFirstBlockAtTheFinalS) {
    // exact_ares hands evaluate_observer_closed_loop its factor of A - B2 C_K: it must be of that
    // matrix as the closed loop forms it (B2_CK = B2 * C_K, A - B2_CK with design_controller's C_K),
    // entry by entry, else the closed loop factors again; and of the returned S, so that (5.28) and
    // the closed loop see the final design.
    for (const Vec& x : {x0, Vec((Vec(2) << 0.55, 0.2).finished())}) {
        const GeneralizedPlant g = plant_at(x, true);
        const coprime::AreSolutions are = coprime::exact_ares(g, params.alpha);
        ASSERT_TRUE(are.control_closed_loop);
        EXPECT_EQ(are.control_closed_loop->balancing(), control::Balancing::diagonal);
        const coprime::Design d = coprime::design_controller(g, are, params, coprime::DesignPath::automatic,
                                                             coprime::ControllerForm::gains);
        const Mat B2_CK = g.B2.value * d.K.CK.value;
        const Mat A11 = g.A.value - B2_CK;
        EXPECT_EQ(are.control_closed_loop->matrix(), A11);
        const Mat G = params.alpha * params.alpha * g.B2.value * g.B2.value.transpose();
        EXPECT_LT((A11 - (g.A.value - G * are.S.value)).norm(), 1e-13 * A11.norm());
        EXPECT_LT(are.control_closed_loop->spectral_abscissa(), 0.0);
        // And the same J with the factor as without it.
        EvaluationRequest req;
        const Evaluation with = evaluate_observer_closed_loop(g, ObserverGains{d.K.BK, d.K.CK, are.control_closed_loop}, req);
        const Evaluation without = evaluate_observer_closed_loop(g, ObserverGains{d.K.BK, d.K.CK, nullptr}, req);
        EXPECT_EQ(with.J, without.J);
        EXPECT_EQ(with.gradient, without.gradient);
    }
}

TEST(ExactAre, SimplifiedNewtonMatchesTheSchurMethod) {
    // The exact AREs from the diagonal start by simplified Newton steps: the stabilizing solutions
    // of SB02MD (plus one Newton step) to rounding level.
    const GeneralizedPlant g = plant_at(x0, false, 0.001);
    const coprime::AreSolutions are = coprime::exact_ares(g, params.alpha);
    const Mat& A = g.A.value;
    const Mat G = params.alpha * params.alpha * g.B2.value * g.B2.value.transpose();
    const Mat Q = g.C2.value.transpose() * g.C2.value;
    const Mat S = control::care(A, G, Q), T = control::care(A.transpose(), Q, G);
    EXPECT_LT((are.S.value - S).norm(), 1e-10 * S.norm());
    EXPECT_LT((are.T.value - T).norm(), 1e-10 * T.norm());
    EXPECT_LT((A.transpose() * are.S.value + are.S.value * A - are.S.value * G * are.S.value + Q).norm(), 1e-13 * Q.norm());
    EXPECT_LT((A * are.T.value + are.T.value * A.transpose() - are.T.value * Q * are.T.value + G).norm(), 1e-13 * G.norm());
}

class CoprimeDerivatives : public ::testing::TestWithParam<coprime::AreSolution> {};

TEST_P(CoprimeDerivatives, AreAndControllerAndObjective) {
    const coprime::AreSolution kind = GetParam();
    auto ares = [&](const GeneralizedPlant& g) {
        return kind == coprime::AreSolution::diagonal ? coprime::diagonal_ares(g, params.alpha) : coprime::exact_ares(g, params.alpha);
    };
    for (const Vec& x : {x0, Vec((Vec(2) << 0.55, 0.2).finished())}) {
        const GeneralizedPlant g = plant_at(x, true);
        const coprime::AreSolutions are = ares(g);
        const coprime::Design d = coprime::design_controller(g, are, params);
        EvaluationRequest req;
        const Evaluation ev = coprime::evaluate(g, params, kind, req);
        for (int k = 0; k < 2; ++k) {
            auto at = [&](const Vec& y) { return plant_at(y, false); };
            EXPECT_LT(fd_relative_error([&](const Vec& y) { return ares(at(y)).S.value; }, x, k, are.S.d[k]), 1e-6);
            EXPECT_LT(fd_relative_error([&](const Vec& y) { return ares(at(y)).T.value; }, x, k, are.T.d[k]), 1e-6);
            auto design_at = [&](const Vec& y) { const GeneralizedPlant gy = at(y); return coprime::design_controller(gy, ares(gy), params); };
            // gamma_min varies slowly (dgamma/dx ~ 3e-3 here) while the exact ARE solutions carry ~1e-12
            // solver noise: h = 1e-4 keeps both the noise and the O(h^2) truncation below 1e-7.
            EXPECT_LT(fd_relative_error([&](const Vec& y) { return scalar(design_at(y).gamma_min); }, x, k, scalar(d.d_gamma_min[k]), 1e-4), 1e-6);
            EXPECT_LT(fd_relative_error([&](const Vec& y) { return design_at(y).K.AK.value; }, x, k, d.K.AK.d[k]), 1e-6);
            EXPECT_LT(fd_relative_error([&](const Vec& y) { return design_at(y).K.BK.value; }, x, k, d.K.BK.d[k]), 1e-6);
            EXPECT_LT(fd_relative_error([&](const Vec& y) { return design_at(y).K.CK.value; }, x, k, d.K.CK.d[k]), 1e-6);
            EvaluationRequest value_only;
            value_only.gradient = false;
            EXPECT_LT(fd_relative_error([&](const Vec& y) { return scalar(coprime::evaluate(at(y), params, kind, value_only).J); }, x, k,
                                        scalar(ev.gradient[k])),
                      1e-6);
        }
        EXPECT_TRUE(ev.closed_loop_stable);
        EXPECT_LT(ev.stability_margin, 0.0);
        EXPECT_NEAR(ev.scalars.at("gamma"), params.beta * ev.scalars.at("gamma_min"), 1e-12);
    }
}

INSTANTIATE_TEST_SUITE_P(DiagonalAndExact, CoprimeDerivatives,
                         ::testing::Values(coprime::AreSolution::diagonal, coprime::AreSolution::exact));

TEST(Coprime, ObjectiveIsTheClosedLoopH2NormSquared) {
    // J against an independent frequency-domain integral of trace(G* G) / pi over [0, inf).
    const GeneralizedPlant g = plant_at(x0, false);
    EvaluationRequest req;
    req.gradient = false;
    const Evaluation ev = coprime::evaluate(g, params, coprime::AreSolution::diagonal, req);
    ASSERT_TRUE(ev.closed_loop.has_value());
    const Mat& A = ev.closed_loop->A;
    const Mat& B = ev.closed_loop->B;
    const Mat& C = ev.closed_loop->C;
    using CMat = Eigen::MatrixXcd;
    // Substitution w = tan(theta) maps [0, inf) to [0, pi/2); composite Simpson with many nodes
    // resolves the lightly damped peaks (zeta = 0.01) to well below the 1e-4 tolerance.
    const int n = 400000;
    double integral = 0.0;
    for (int i = 0; i <= n; ++i) {
        const double th = (M_PI / 2) * i / n * (1 - 1e-12);
        const double w = std::tan(th), jac = 1.0 + w * w;
        const CMat G = C.cast<std::complex<double>>() *
                       (std::complex<double>(0, w) * CMat::Identity(A.rows(), A.rows()) - A.cast<std::complex<double>>())
                           .partialPivLu()
                           .solve(B.cast<std::complex<double>>());
        const double f = G.squaredNorm() * jac;
        const double weight = (i == 0 || i == n) ? 1 : (i % 2 ? 4 : 2);
        integral += weight * f;
    }
    integral *= (M_PI / 2) / n / 3.0 / M_PI;
    EXPECT_NEAR(ev.J, integral, 1e-4 * ev.J);
}

TEST(Coprime, RequiresABlockDiagonalPlant) {
    const GeneralizedPlant g = TransferFunctionWeighting(weights()).generalized_plant(test_support::synthetic_modal_plant(x0, false));
    EvaluationRequest req;
    EXPECT_THROW(coprime::evaluate(g, params, coprime::AreSolution::diagonal, req), Error);
}

namespace {
double relative_difference(const Mat& a, const Mat& b) { return (a - b).norm() / std::max(b.norm(), 1e-300); }
}  // namespace

TEST(CoprimeFastPaths, DiagonalDesignEqualsTheDenseFormulas) {
    for (double zeta : {0.01, 0.001})
        for (const Vec& x : {x0, Vec((Vec(2) << 0.55, 0.2).finished())}) {
            const GeneralizedPlant g = plant_at(x, true, zeta);
            const coprime::AreSolutions are = coprime::diagonal_ares(g, params.alpha);
            const coprime::Design fast = coprime::design_controller(g, are, params);
            const coprime::Design dense = coprime::design_controller(g, are, params, coprime::DesignPath::dense);
            EXPECT_NEAR(fast.gamma_min, dense.gamma_min, 1e-14 * dense.gamma_min);
            EXPECT_NEAR(fast.lambda_gap, dense.lambda_gap, 1e-12);
            EXPECT_NEAR(fast.crossing_distance, dense.crossing_distance, 1e-10 * dense.crossing_distance);
            EXPECT_LT(relative_difference(fast.K.AK.value, dense.K.AK.value), 1e-13);
            EXPECT_LT(relative_difference(fast.K.BK.value, dense.K.BK.value), 1e-13);
            EXPECT_LT(relative_difference(fast.K.CK.value, dense.K.CK.value), 1e-13);
            for (int k = 0; k < g.design_size(); ++k) {
                EXPECT_NEAR(fast.d_gamma_min[k], dense.d_gamma_min[k], 1e-12 * std::abs(dense.d_gamma_min[k]) + 1e-300);
                EXPECT_LT(relative_difference(fast.K.AK.d[k], dense.K.AK.d[k]), 1e-12);
                EXPECT_LT(relative_difference(fast.K.BK.d[k], dense.K.BK.d[k]), 1e-12);
                EXPECT_LT(relative_difference(fast.K.CK.d[k], dense.K.CK.d[k]), 1e-12);
            }
        }
}

namespace {
/// The coprime design for `kind`, evaluated by the observer-form fast path and by the general
/// closed-loop path (the pair the CoprimeFastPaths tests compare).
std::pair<Evaluation, Evaluation> fast_and_general(const GeneralizedPlant& g, coprime::AreSolution kind,
                                                   const coprime::Parameters& p) {
    const coprime::AreSolutions are =
        kind == coprime::AreSolution::diagonal ? coprime::diagonal_ares(g, p.alpha) : coprime::exact_ares(g, p.alpha);
    const coprime::Design d = coprime::design_controller(g, are, p);
    EvaluationRequest req;
    return {evaluate_observer_closed_loop(g, d.K, req), evaluate_closed_loop(close_loop(g, d.K), req)};
}
}  // namespace

// The crossing distance gap / |grad gap| behind the kink warning, against central differences of
// the gap lambda_1 - lambda_2 = lambda_gap lambda_1 (exact AREs: a dense S T).
TEST(Coprime, CrossingDistanceMatchesFiniteDifferencesOfTheEigenvalueGap) {
    auto gap_at = [](const Vec& x, bool derivatives) {
        const GeneralizedPlant g = plant_at(x, derivatives);
        const coprime::Design d = coprime::design_controller(g, coprime::exact_ares(g, params.alpha), params);
        const double lambda = d.gamma_min * d.gamma_min - 1.0;
        return std::pair{d.lambda_gap * lambda, d.crossing_distance};
    };
    for (const Vec& x : {x0, Vec((Vec(2) << 0.55, 0.2).finished())}) {
        const auto [gap, distance] = gap_at(x, true);
        Vec grad(x.size());
        const double h = 1e-6;
        for (Eigen::Index k = 0; k < x.size(); ++k) {
            Vec xp = x, xm = x;
            xp[k] += h, xm[k] -= h;
            grad[k] = (gap_at(xp, false).first - gap_at(xm, false).first) / (2 * h);
        }
        ASSERT_TRUE(std::isfinite(distance));
        // Central differences of eigenvalues computed to ~1e-15 relative: 1e-5 leaves room for both.
        EXPECT_NEAR(distance, gap / grad.norm(), 1e-5 * distance) << x.transpose();
    }
}

TEST(CoprimeFastPaths, ObserverClosedLoopEqualsTheGeneralClosedLoop) {
    // evaluate_observer_closed_loop (block-triangular Gramians, gradient contracted blockwise)
    // against evaluate_closed_loop on the assembled 2n-state loop with its derivative matrices.
    for (const coprime::AreSolution kind : {coprime::AreSolution::diagonal, coprime::AreSolution::exact})
        for (double zeta : {0.01, 0.001})
            for (const Vec& x : {x0, Vec((Vec(2) << 0.55, 0.2).finished())}) {
                const auto [fast, general] = fast_and_general(plant_at(x, true, zeta), kind, params);
                EXPECT_NEAR(fast.J, general.J, 1e-12 * general.J);
                EXPECT_LT((fast.gradient - general.gradient).norm(), 1e-11 * general.gradient.norm());
                EXPECT_NEAR(fast.stability_margin, general.stability_margin, 1e-9 * std::abs(general.stability_margin));
                ASSERT_TRUE(fast.closed_loop && general.closed_loop);
                EXPECT_EQ(fast.closed_loop->A, general.closed_loop->A);
                EXPECT_EQ(fast.closed_loop->B, general.closed_loop->B);
                EXPECT_EQ(fast.closed_loop->C, general.closed_loop->C);
            }
}

TEST(CoprimeFastPaths, GainsFormGivesTheFullControllersObjective) {
    // coprime::evaluate designs the gains alone (ControllerForm::gains, A_K implied): the same
    // B_K, C_K and gamma as the full design, no A_K, and J and gradient equal to those of the
    // full ControllerMatrices, for both design paths (diagonal and dense S, T) and the exact AREs.
    for (const coprime::AreSolution kind : {coprime::AreSolution::diagonal, coprime::AreSolution::exact})
        for (const coprime::DesignPath path : {coprime::DesignPath::automatic, coprime::DesignPath::dense})
            for (const Vec& x : {x0, Vec((Vec(2) << 0.55, 0.2).finished())}) {
                const GeneralizedPlant g = plant_at(x, true);
                const coprime::AreSolutions are =
                    kind == coprime::AreSolution::diagonal ? coprime::diagonal_ares(g, params.alpha) : coprime::exact_ares(g, params.alpha);
                const coprime::Design full = coprime::design_controller(g, are, params, path);
                const coprime::Design gains = coprime::design_controller(g, are, params, path, coprime::ControllerForm::gains);
                SCOPED_TRACE(::testing::Message() << "kind " << static_cast<int>(kind) << " path " << static_cast<int>(path)
                                                  << " x " << x.transpose());
                EXPECT_EQ(gains.K.AK.value.size(), 0);
                EXPECT_TRUE(gains.K.AK.d.empty());
                EXPECT_EQ(gains.K.BK.value, full.K.BK.value);
                EXPECT_EQ(gains.K.CK.value, full.K.CK.value);
                ASSERT_EQ(gains.K.BK.d.size(), full.K.BK.d.size());
                for (std::size_t k = 0; k < full.K.BK.d.size(); ++k) {
                    EXPECT_EQ(gains.K.BK.d[k], full.K.BK.d[k]);
                    EXPECT_EQ(gains.K.CK.d[k], full.K.CK.d[k]);
                }
                EXPECT_EQ(gains.gamma, full.gamma);
                EXPECT_EQ(gains.d_gamma_min, full.d_gamma_min);
                EvaluationRequest req;
                const Evaluation with_AK = evaluate_observer_closed_loop(g, full.K, req);
                const Evaluation implied = evaluate_observer_closed_loop(g, ObserverGains{gains.K.BK, gains.K.CK, nullptr}, req);
                EXPECT_NEAR(implied.J, with_AK.J, 1e-12 * with_AK.J);
                EXPECT_LT((implied.gradient - with_AK.gradient).norm(), 1e-12 * with_AK.gradient.norm());
            }
    // The objective itself (automatic path) is that of the gains.
    for (const coprime::AreSolution kind : {coprime::AreSolution::diagonal, coprime::AreSolution::exact}) {
        const GeneralizedPlant g = plant_at(x0, true);
        const coprime::AreSolutions are =
            kind == coprime::AreSolution::diagonal ? coprime::diagonal_ares(g, params.alpha) : coprime::exact_ares(g, params.alpha);
        EvaluationRequest req;
        const Evaluation full = evaluate_observer_closed_loop(g, coprime::design_controller(g, are, params).K, req);
        const Evaluation ev = coprime::evaluate(g, params, kind, req);
        EXPECT_NEAR(ev.J, full.J, 1e-12 * full.J);
        EXPECT_LT((ev.gradient - full.gradient).norm(), 1e-12 * full.gradient.norm());
        ASSERT_TRUE(ev.controller && full.controller);
        EXPECT_LT((ev.controller->A - full.controller->A).norm(), 1e-14 * full.controller->A.norm());
    }
}

TEST(CoprimeFastPaths, ObserverClosedLoopEqualsTheGeneralClosedLoopOnTheThesisBeam) {
    // The Sec. 6.1 beam (10 modes, zeta = 0.001, 21 plant states) at the points of
    // tests/test_gradients.cpp: the fast path must agree with the general one far below the
    // 1e-6 of the finite-difference checks.
    const engine::PluginHost host({std::string(FLEXLOC_BINARY_DIR) + "/lib/flexloc/plugins"});
    const engine::Case c = engine::load_case(engine::Config::load(std::string(FLEXLOC_SOURCE_DIR) + "/configs/thesis/beam_6_1.toml"), host);
    const coprime::Parameters beam{100.0, 1.02};
    for (const coprime::AreSolution kind : {coprime::AreSolution::diagonal, coprime::AreSolution::exact})
        for (const auto& point : {std::pair{0.25, 0.65}, {0.1, 0.9}, {0.4, 0.55}, {0.35, 0.35}}) {
            const Vec x = (Vec(2) << point.first, point.second).finished();
            const auto [fast, general] =
                fast_and_general(block_diagonalize(c.weighting->generalized_plant(c.structure->modal_plant(x, true))), kind, beam);
            EXPECT_NEAR(fast.J, general.J, 1e-10 * general.J) << x.transpose();
            for (int k = 0; k < 2; ++k)
                EXPECT_NEAR(fast.gradient[k], general.gradient[k], 1e-9 * general.gradient.norm()) << x.transpose() << " k = " << k;
        }
}
