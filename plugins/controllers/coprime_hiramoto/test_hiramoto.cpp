// Hiramoto's controller: Lemma 4.1.2's closed forms solve the undamped AREs exactly, and the
// objective's gradient matches finite differences on both evaluation plants.
#include "hiramoto.hpp"
#include "finite_difference.hpp"
#include "synthetic_plant.hpp"

#include "flexloc/control.hpp"
#include "flexloc/modal.hpp"
#include "flexloc/weights.hpp"

#include <gtest/gtest.h>

using namespace flexloc;

namespace {
const Vec x0 = (Vec(2) << 0.3, 0.8).finished();

SignalWeights weights() {
    SignalWeights w;
    w.disturbance = {TransferFunction{{10.0}, {0.03, 1.0}}};
    w.sensor_noise.assign(2, TransferFunction{{1e-3}, {1.0}});
    w.error.assign(3, TransferFunction{{1.0}, {1.0}});
    w.control.assign(2, TransferFunction{{0.4}, {1.0}});
    return w;
}
}  // namespace

TEST(Hiramoto, LemmaSolvesTheUndampedAres) {
    // S = Omega^2 / alpha and T = alpha Omega^-2 satisfy (4.9)-(4.10) when zeta = 0 (Lemma 4.1.2).
    ModalPlant m = test_support::synthetic_modal_plant(x0, false);
    m.zeta.setZero();
    const ModalStateSpace s = first_modal_form(m);
    const double alpha = 3.0;
    Vec w2(2 * m.modes());
    for (int i = 0; i < m.modes(); ++i) w2[2 * i] = w2[2 * i + 1] = m.omega.value[i] * m.omega.value[i];
    const Mat S = (w2 / alpha).asDiagonal();
    const Mat T = (alpha * w2.cwiseInverse()).asDiagonal();
    const Mat& A = s.A.value;
    const Mat& B2 = s.B2.value;
    const Mat& C2 = s.C2.value;
    const Mat r1 = A.transpose() * S + S * A - alpha * alpha * S * B2 * B2.transpose() * S + C2.transpose() * C2;
    const Mat r2 = A * T + T * A.transpose() - T * C2.transpose() * C2 * T + alpha * alpha * B2 * B2.transpose();
    EXPECT_LT(r1.norm(), 1e-10 * (C2.transpose() * C2).norm());
    EXPECT_LT(r2.norm(), 1e-10 * (B2 * B2.transpose()).norm() * alpha * alpha);
}

TEST(Hiramoto, GradientMatchesFiniteDifferences) {
    for (hiramoto::EvaluateOn on : {hiramoto::EvaluateOn::weighted_plant, hiramoto::EvaluateOn::design_plant}) {
        hiramoto::Parameters p;
        p.alpha = 2.0;
        p.beta = 1.05;
        p.evaluate_on = on;
        auto eval = [&](const Vec& x, bool grad) {
            const ModalPlant m = test_support::synthetic_modal_plant(x, grad);
            const GeneralizedPlant g = TransferFunctionWeighting(weights()).generalized_plant(m);
            EvaluationRequest r;
            r.gradient = grad;
            return hiramoto::evaluate(EvaluationContext{m, g}, p, r);
        };
        const Evaluation ev = eval(x0, true);
        EXPECT_TRUE(ev.closed_loop_stable);
        for (int k = 0; k < 2; ++k)
            EXPECT_LT(test_support::fd_relative_error([&](const Vec& y) { return test_support::scalar(eval(y, false).J); }, x0, k,
                                                      test_support::scalar(ev.gradient[k])),
                      1e-6);
    }
}
