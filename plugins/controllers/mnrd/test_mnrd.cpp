// MNRD: T_zw against the normal-equation formula, the H2 integral against an independent brute
// force rule, Thm 4.1.7 (optimistic value <= gamma_min of the exact H-infinity design), and both
// gradients against central finite differences.
#include "mnrd.hpp"
#include "finite_difference.hpp"
#include "synthetic_plant.hpp"

#include "hinf.hpp"

#include "flexloc/errors.hpp"
#include "flexloc/modal.hpp"
#include "flexloc/weights.hpp"

#include <gtest/gtest.h>

#include <cmath>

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
