// MNRD: T_zw against the normal-equation formula, the H2 integral against an independent brute
// force rule, Thm 4.1.7 (optimistic value <= gamma_min of the exact H-infinity design), both
// gradients against central finite differences, and the reverse-mode contraction of
// frequency_response::PlantResponse against its forward-mode matrices dT.
#include "mnrd.hpp"
#include "finite_difference.hpp"
#include "synthetic_plant.hpp"

#include "hinf.hpp"

#include "flexloc/engine/config.hpp"
#include "flexloc/engine/pipeline.hpp"
#include "flexloc/engine/plugin_host.hpp"
#include "flexloc/errors.hpp"
#include "flexloc/modal.hpp"
#include "flexloc/weights.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

using namespace flexloc;
using test_support::fd_relative_error;
using test_support::scalar;
using cd = std::complex<double>;

namespace {

SignalWeights weights(double noise = 1e-3) {
    SignalWeights w;
    w.disturbance = {TransferFunction{{10.0}, {0.03, 1.0}}};
    w.sensor_noise.assign(2, TransferFunction{{noise}, {1.0}});
    w.error.assign(3, TransferFunction{{1.0}, {1.0}});
    w.control.assign(2, TransferFunction{{0.4}, {1.0}});
    return w;
}

GeneralizedPlant plant_at(const Vec& x, bool derivatives, double zeta = 0.01, double noise = 1e-3) {
    return TransferFunctionWeighting(weights(noise)).generalized_plant(test_support::synthetic_modal_plant(x, derivatives, 4, zeta));
}

const Vec x0 = (Vec(2) << 0.3, 0.8).finished();
const Vec x1 = (Vec(2) << 0.55, 0.2).finished();

// The reference is computed in long double: the normal equations square the condition number of
// P21 (sensor noise 1e-3 next to resonant rates), which double precision cannot afford.
using cld = std::complex<long double>;
using LMat = Eigen::Matrix<cld, Eigen::Dynamic, Eigen::Dynamic>;
LMat transfer(const Mat& A, const Mat& B, const Mat& C, const Mat& D, double w) {
    const int n = static_cast<int>(A.rows());
    return C.cast<long double>().cast<cld>() *
               (cld(0, w) * LMat::Identity(n, n) - A.cast<long double>().cast<cld>()).partialPivLu().solve(B.cast<long double>().cast<cld>()) +
           D.cast<long double>().cast<cld>();
}

}  // namespace

TEST(Mnrd, ResponseMatchesTheThesisFormula) {
    // Sec. 4.1.5 with P12^-L = (P12* P12)^-1 P12*, P21^-R = P21* (P21 P21*)^-1, straight from
    // the state space; and T must be invariant under the block diagonalization of Thm 2.6.1.
    // 1e-7: at the mode-1 resonance (w ~ 1) the double-precision projectors carry ~2e-8 relative
    // error (P21 with noise 1e-3 next to resonant rates is ill-conditioned).
    const GeneralizedPlant g = plant_at(x0, false);
    const frequency_response::PlantResponse T(g, false);
    const frequency_response::PlantResponse Tb(block_diagonalize(g), false);
    for (double w : {0.3, 1.0, 4.4, 17.0, 250.0}) {
        const LMat P11 = transfer(g.A.value, g.B1.value, g.C1.value, g.D11.value, w);
        const LMat P12 = transfer(g.A.value, g.B2.value, g.C1.value, g.D12.value, w);
        const LMat P21 = transfer(g.A.value, g.B1.value, g.C2.value, g.D21.value, w);
        const LMat left = (P12.adjoint() * P12).inverse() * P12.adjoint();
        const LMat right = P21.adjoint() * (P21 * P21.adjoint()).inverse();
        const LMat lexpected = P11 - P12 * left * P11 * right * P21;
        const frequency_response::CMat expected = lexpected.unaryExpr([](const cld& z) { return cd(double(z.real()), double(z.imag())); });
        EXPECT_LT((T.at(w, nullptr) - expected).norm(), 1e-7 * expected.norm()) << "w = " << w;
        EXPECT_LT((Tb.at(w, nullptr) - expected).norm(), 1e-7 * expected.norm()) << "w = " << w;
    }
}

TEST(Mnrd, H2IntegralMatchesABruteForceRule) {
    // Composite Simpson on w = tan(theta) with many nodes (zeta = 0.01 keeps the peaks resolvable).
    const GeneralizedPlant g = plant_at(x0, false);
    const frequency_response::PlantResponse T(g, false);
    const frequency_response::Value v = mnrd::optimistic_h2sq(T, mnrd::Parameters{}, false);
    const int n = 400000;
    double integral = 0.0;
    for (int i = 0; i <= n; ++i) {
        const double th = (M_PI / 2) * i / n * (1 - 1e-12);
        const double w = std::tan(th), jac = 1.0 + w * w;
        const double weight = (i == 0 || i == n) ? 1 : (i % 2 ? 4 : 2);
        integral += weight * T.at(w, nullptr).squaredNorm() * jac;
    }
    integral *= (M_PI / 2) / n / 3.0 / M_PI;
    EXPECT_NEAR(v.value, integral, 1e-6 * integral);
}

TEST(Mnrd, OptimisticValueIsALowerBoundOfGammaMin) {
    // Thm 4.1.7: no controller can remove the part T_zw of w -> z, so the optimistic value is at
    // most the optimal H-infinity level gamma_min of the exact design.
    for (const Vec& x : {x0, x1}) {
        for (double noise : {1e-3, 1e-5}) {
            const GeneralizedPlant g = plant_at(x, false, 0.01, noise);
            const frequency_response::Value v = frequency_response::peak(frequency_response::PlantResponse(g, false), {}, false);
            const GeneralizedPlant gb = block_diagonalize(g);
            const double gmin = hinf::gamma_min(gb, hinf::scale(gb), hinf::Method::exact, hinf::Parameters{}, false).value;
            EXPECT_LE(v.value, gmin * (1 + 1e-9)) << "noise " << noise;
            EXPECT_GT(v.value, 0.0);
        }
    }
}

TEST(Mnrd, TheOtherValueIsComputedOnlyForAReport) {
    // An optimizer's evaluation (report = false) computes only the objective; a report adds the
    // other value. J, its gradient and the objective's own scalar are the same either way.
    for (mnrd::Objective objective : {mnrd::Objective::h2, mnrd::Objective::hinf}) {
        mnrd::Parameters p;
        p.objective = objective;
        const bool h2 = objective == mnrd::Objective::h2;
        EvaluationRequest plain, report;
        report.report = true;
        const GeneralizedPlant g = plant_at(x0, true);
        const Evaluation a = mnrd::evaluate(g, p, plain), b = mnrd::evaluate(g, p, report);
        EXPECT_EQ(a.J, b.J);
        EXPECT_EQ(a.gradient, b.gradient);
        const char* own = h2 ? "mnrd_h2sq" : "mnrd_hinf";
        const char* other = h2 ? "mnrd_hinf" : "mnrd_h2sq";
        ASSERT_TRUE(a.scalars.count(own) && b.scalars.count(own) && b.scalars.count(other));
        EXPECT_EQ(a.scalars.at(own), a.J);
        EXPECT_EQ(b.scalars.at(own), b.J);
        EXPECT_EQ(a.scalars.count(other), 0u) << other << " computed without a report";
        EXPECT_GT(b.scalars.at(other), 0.0);
        EXPECT_LT(a.scalars.at("mnrd_evaluations"), b.scalars.at("mnrd_evaluations"));
    }
}

TEST(Mnrd, GradientsMatchFiniteDifferences) {
    for (mnrd::Objective objective : {mnrd::Objective::h2, mnrd::Objective::hinf}) {
        mnrd::Parameters p;
        p.objective = objective;
        for (const Vec& x : {x0, x1}) {
            EvaluationRequest req;
            const Evaluation ev = mnrd::evaluate(plant_at(x, true), p, req);
            EvaluationRequest value_only;
            value_only.gradient = false;
            for (int k = 0; k < 2; ++k) {
                // h = 1e-5: the adaptive partition may change between x +- h; its 1e-10 relative
                // error over 2h stays below 1e-5 of the derivative.
                const double e = fd_relative_error([&](const Vec& y) { return scalar(mnrd::evaluate(plant_at(y, false), p, value_only).J); },
                                                   x, k, scalar(ev.gradient[k]), 1e-5);
                EXPECT_LT(e, 1e-5) << (objective == mnrd::Objective::h2 ? "h2" : "hinf") << " k = " << k;
            }
        }
    }
}
namespace {

// Every derivative of the plant (A, B1, B2, C1, C2, D11, D12, D21) replaced by a dense random
// matrix: the contraction is linear in the derivative data, so this exercises every term of it,
// including those the thesis plants leave zero (dA, dB1, dD of point actuators).
GeneralizedPlant with_random_derivatives(GeneralizedPlant g, unsigned seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> normal;
    for (DMat* m : {&g.A, &g.B1, &g.B2, &g.C1, &g.C2, &g.D11, &g.D12, &g.D21})
        for (Mat& d : m->d) d = Mat::NullaryExpr(m->value.rows(), m->value.cols(), [&] { return normal(rng); });
    return g;
}

frequency_response::CMat random_complex(Eigen::Index rows, Eigen::Index cols, unsigned seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> normal;
    return frequency_response::CMat::NullaryExpr(rows, cols, [&] { return cd(normal(rng), normal(rng)); });
}

// The size of the terms whose sum is dT_k (Sec. 5.11, chain rule through the projectors, with
// ||d(P P^+)|| <= 2 ||dP|| ||P^+||), from P and dP in long double straight from the state space:
// any evaluation of Re tr(W* dT_k) carries a rounding error of about eps ||W|| times this, however
// much the terms cancel.
std::vector<double> term_sizes(const GeneralizedPlant& g, double w, frequency_response::Part part) {
    auto lift = [](const Mat& m) -> LMat { return m.cast<long double>().cast<cld>(); };
    auto norm = [](const LMat& m) { return double(m.norm()); };
    auto pinv_norm = [](const LMat& P) {  // 1 / sigma_min(P)
        const Eigen::JacobiSVD<LMat> svd(P);
        return double(1.0L / svd.singularValues()(svd.singularValues().size() - 1));
    };
    const int n = g.states();
    const Eigen::PartialPivLU<LMat> lu(cld(0, w) * LMat::Identity(n, n) - lift(g.A.value));
    const LMat RB1 = lu.solve(lift(g.B1.value)), RB2 = lu.solve(lift(g.B2.value));
    const LMat C1 = lift(g.C1.value), C2 = lift(g.C2.value);
    const LMat P11 = C1 * RB1 + lift(g.D11.value), P12 = C1 * RB2 + lift(g.D12.value), P21 = C2 * RB1 + lift(g.D21.value);
    const bool x_side = part != frequency_response::Part::full_control, y_side = part != frequency_response::Part::full_information;
    const double p12 = pinv_norm(P12), p21 = pinv_norm(P21.adjoint());
    std::vector<double> sizes;
    for (int k = 0; k < g.design_size(); ++k) {
        // d[(sI - A)^-1 B] = (sI - A)^-1 (dA (sI - A)^-1 B + dB)
        const LMat dA = lift(g.A.d[k]);
        const LMat dRB1 = lu.solve(dA * RB1 + lift(g.B1.d[k])), dRB2 = lu.solve(dA * RB2 + lift(g.B2.d[k]));
        const double dP11 = norm(lift(g.C1.d[k]) * RB1 + C1 * dRB1 + lift(g.D11.d[k]));
        const double dP12 = norm(lift(g.C1.d[k]) * RB2 + C1 * dRB2 + lift(g.D12.d[k]));
        const double dP21 = norm(lift(g.C2.d[k]) * RB1 + C2 * dRB1 + lift(g.D21.d[k]));
        const double dM = dP11 + (y_side ? 2.0 * norm(P11) * dP21 * p21 : 0.0);  // ||Pi|| <= 1
        sizes.push_back(dP11 + dM + (x_side ? 2.0 * dP12 * p12 * norm(P11) : 0.0));
    }
    return sizes;
}

// contract(W) against Re tr(W* dT_k) of the forward-mode matrices, at the frequencies given and
// at every resonance, for W = 2 T (the H2 integrand), u v* (a singular value) and a random W.
void expect_contraction_matches_forward(const GeneralizedPlant& g, const std::vector<double>& frequencies, const std::string& what) {
    for (frequency_response::Part part : {frequency_response::Part::optimistic, frequency_response::Part::full_information, frequency_response::Part::full_control}) {
        const frequency_response::PlantResponse T(g, true, part);
        std::vector<double> ws = frequencies;
        for (const auto& [w, d] : T.resonances()) ws.push_back(w);
        frequency_response::PlantResponse::Point point;
        for (double w : ws) {
            std::vector<frequency_response::CMat> dT;
            const frequency_response::CMat t = T.at(w, &dT);
            T.evaluate(w, point);
            const std::vector<double> sizes = term_sizes(g, w, part);
            ASSERT_EQ(static_cast<int>(dT.size()), T.design_size());
            const Eigen::JacobiSVD<frequency_response::CMat> svd(t, Eigen::ComputeThinU | Eigen::ComputeThinV);
            const frequency_response::CMat uv = svd.matrixU().col(0) * svd.matrixV().col(0).adjoint();
            for (const frequency_response::CMat& W : {frequency_response::CMat(2.0 * t), uv, random_complex(t.rows(), t.cols(), 7)}) {
                Vec g_reverse(T.design_size());
                T.contract(point, W, g_reverse);
                for (int k = 0; k < T.design_size(); ++k) {
                    const double g_forward = (W.conjugate().cwiseProduct(dT[k])).sum().real();
                    // 1e-10 of the terms' size: measured up to 1.6e-11 (w = 0 with sensor noise
                    // 1e-5, where P itself is a sum of much larger modal terms); relative to |g_k| the
                    // two agree to ~1e-14 where the terms do not cancel, but at a resonance with
                    // noise 1e-5 both carry errors of up to 100 % of a g_k that is 1e-7 of its terms.
                    EXPECT_LE(std::abs(g_reverse[k] - g_forward), 1e-10 * W.norm() * sizes[k])
                        << what << ", part " << static_cast<int>(part) << ", w = " << w << ", k = " << k << ": " << g_reverse[k] << " vs " << g_forward;
                }
            }
        }
    }
}

// The Sec. 6.1 beam of configs/thesis/beam_6_1_mnrd.toml (Table 6.2 weights, sensor noise 1e-5).
GeneralizedPlant thesis_beam(const Vec& x) {
    engine::PluginHost host({std::string(FLEXLOC_BINARY_DIR) + "/lib/flexloc/plugins"});
    const engine::Case c = engine::load_case(engine::Config::load(std::string(FLEXLOC_SOURCE_DIR) + "/configs/thesis/beam_6_1_mnrd.toml"), host);
    return c.weighting->generalized_plant(c.structure->modal_plant(x, true));
}

}  // namespace

TEST(Mnrd, ContractedDerivativeEqualsTheForwardMatrices) {
    const std::vector<double> frequencies{0.0, 0.3, 1.0, 4.4, 17.0, 250.0};
    expect_contraction_matches_forward(plant_at(x0, true), frequencies, "synthetic x0");
    expect_contraction_matches_forward(plant_at(x1, true, 0.01, 1e-5), frequencies, "synthetic x1, noise 1e-5");
    expect_contraction_matches_forward(with_random_derivatives(plant_at(x0, true), 3), frequencies, "synthetic, every derivative");
    expect_contraction_matches_forward(block_diagonalize(plant_at(x1, true)), frequencies, "block-diagonalized");
    const std::vector<double> beam_frequencies{0.0, 0.5, 9.87, 39.5, 200.0, 3000.0};
    for (const Vec& x : {Vec((Vec(2) << 0.25, 0.65).finished()), Vec((Vec(2) << 0.35, 0.35).finished())})
        expect_contraction_matches_forward(thesis_beam(x), beam_frequencies, "beam_6_1");
}

TEST(Mnrd, PeakIsTheReferenceMaximumLocatedFromTheFastSamples) {
    // frequency_response::peak samples its grid with `evaluate` and reports the forward-mode
    // `at`'s values: the peak must be exactly the reference sigma_max at its own frequency, and no
    // lower than the reference's maximum over a dense scan (every resonance +- 6 half-widths in
    // 1/8 steps and a log grid 20x finer than the peak's), for every part; and not above it by
    // more than the scan's own resolution.
    for (const GeneralizedPlant& g : {plant_at(x0, false), plant_at(x1, false, 0.01, 1e-5), thesis_beam((Vec(2) << 0.25, 0.65).finished())}) {
        for (frequency_response::Part part : {frequency_response::Part::optimistic, frequency_response::Part::full_information, frequency_response::Part::full_control}) {
            const frequency_response::PlantResponse T(g, false, part);
            const frequency_response::Value v = frequency_response::peak(T, {}, false);
            EXPECT_EQ(v.value, frequency_response::singular_value_at(T, v.frequency, false).value) << "part " << static_cast<int>(part);
            std::vector<double> scan;
            // The search's domain: [w_min / 2, w_max] (the first sample is refined down to half of
            // it; the full-control part peaks at w -> 0 with rate sensors).
            for (int i = 0; i < 10000; ++i) scan.push_back(0.05 * std::pow(2e5, i / 9999.0));
            for (const auto& [w, d] : T.resonances())
                for (int k = -48; k <= 48; ++k) scan.push_back(w + k * d / 8.0);
            // best: over the scan; inside: from w_min up, where the maxima are interior and Brent's
            // tolerance in w costs only its square in sigma (at the domain's end, a slope, ~1e-9).
            double best = 0.0, inside = 0.0;
            for (double w : scan) {
                if (!(w > 0.0)) continue;
                const double s = frequency_response::singular_value_at(T, w, false).value;
                best = std::max(best, s);
                if (w >= 0.1) inside = std::max(inside, s);
            }
            EXPECT_GE(v.value, inside * (1.0 - 1e-12)) << "part " << static_cast<int>(part);
            // The scan has a point within 1/16 half-width of the peak, which lies at most ~0.2 % below it;
            // 5e-3 is that bound with a margin of 2.5x.
            EXPECT_LE(v.value, best * (1.0 + 5e-3)) << "part " << static_cast<int>(part);
        }
    }
}
