// evaluate_observer_closed_loop's gradient (dA_K contracted through its pieces, J_A only in thin
// products, closed_loop.cpp) against the dense contraction it replaced (the 2n x 2n J_A of
// h2_sensitivities_block_triangular with the controller's own dA_K) and the general closed loop;
// the ObserverGains overload (A_K implied) against the ControllerMatrices one.
#include "core/exactly_zero.hpp"
#include "flexloc/closed_loop.hpp"
#include "flexloc/control.hpp"
#include "flexloc/errors.hpp"

#include <gtest/gtest.h>

#include <limits>
#include <random>
#include <string>
#include <tuple>

using namespace flexloc;

namespace {

Mat random_matrix(long rows, long cols, std::mt19937& rng, double scale = 1.0) {
    std::normal_distribution<double> g(0.0, scale);
    Mat M(rows, cols);
    for (long i = 0; i < rows; ++i)
        for (long j = 0; j < cols; ++j) M(i, j) = g(rng);
    return M;
}

struct ObserverCase {
    GeneralizedPlant plant;
    ControllerMatrices K;
};

// A random plant (n states, nu controls, ny measurements, nd design variables) around a stable
// A = -2 I + 0.3 random with a small observer controller A_K = A - B2 C_K + B_K C2 and consistent
// derivatives; `plant_A_depends_on_x` false makes every dA zero (point pairs on a modal beam).
ObserverCase observer_case(long n, long nu, long ny, int nd, bool plant_A_depends_on_x, unsigned seed) {
    std::mt19937 rng(seed);
    const long nw = 2, nz = 3;
    ObserverCase c;
    GeneralizedPlant& p = c.plant;
    p.A.value = -2.0 * Mat::Identity(n, n) + random_matrix(n, n, rng, 0.3);
    p.B1.value = random_matrix(n, nw, rng);
    p.B2.value = random_matrix(n, nu, rng);
    p.C1.value = random_matrix(nz, n, rng);
    p.C2.value = random_matrix(ny, n, rng);
    p.D11.value = Mat::Zero(nz, nw);
    p.D12.value = random_matrix(nz, nu, rng);
    p.D21.value = random_matrix(ny, nw, rng);
    p.D22.value = Mat::Zero(ny, nu);
    const double gain = 0.2 / std::sqrt(static_cast<double>(n));
    c.K.CK.value = random_matrix(nu, n, rng, gain);
    c.K.BK.value = random_matrix(n, ny, rng, gain);
    c.K.AK.value = p.A.value - p.B2.value * c.K.CK.value + c.K.BK.value * p.C2.value;
    for (int k = 0; k < nd; ++k) {
        p.A.d.push_back(plant_A_depends_on_x ? random_matrix(n, n, rng, 0.1) : Mat::Zero(n, n));
        p.B1.d.push_back(random_matrix(n, nw, rng));
        p.B2.d.push_back(random_matrix(n, nu, rng));
        p.C1.d.push_back(random_matrix(nz, n, rng));
        p.C2.d.push_back(random_matrix(ny, n, rng));
        p.D11.d.push_back(Mat::Zero(nz, nw));
        p.D12.d.push_back(random_matrix(nz, nu, rng));
        p.D21.d.push_back(random_matrix(ny, nw, rng));
        p.D22.d.push_back(Mat::Zero(ny, nu));
        c.K.CK.d.push_back(random_matrix(nu, n, rng, gain));
        c.K.BK.d.push_back(random_matrix(n, ny, rng, gain));
        c.K.AK.d.push_back(p.A.d[k] - p.B2.d[k] * c.K.CK.value - p.B2.value * c.K.CK.d[k] + c.K.BK.d[k] * p.C2.value +
                           c.K.BK.value * p.C2.d[k]);
    }
    return c;
}

// The contraction evaluate_observer_closed_loop used before (main 1fa5a81): the dense J_A~ of the
// block-triangular loop mapped to (x, x_K) blockwise and contracted with the controller's dA_K.
Vec dense_contraction(const GeneralizedPlant& plant, const ControllerMatrices& K, double& J) {
    const long n = plant.states();
    const Mat &A = plant.A.value, &B1 = plant.B1.value, &B2 = plant.B2.value, &C1 = plant.C1.value,
              &C2 = plant.C2.value, &D12 = plant.D12.value, &D21 = plant.D21.value;
    const Mat &BK = K.BK.value, &CK = K.CK.value;
    const Mat B2_CK = B2 * CK, BK_C2 = BK * C2;
    Mat Bt(2 * n, B1.cols()), Ct(C1.rows(), 2 * n);
    Bt << B1, BK * D21;
    Ct << C1, D12 * CK;
    Bt.bottomRows(n) += B1;
    Ct.leftCols(n) -= D12 * CK;
    const control::H2Sensitivities h2 = control::h2_sensitivities_block_triangular(A - B2_CK, B2_CK, A + BK_C2, Bt, Ct);
    J = h2.J;
    const Mat& P = h2.J_A;
    const Mat G11 = P.topLeftCorner(n, n) + P.bottomLeftCorner(n, n);
    const Mat G12 = P.topRightCorner(n, n) + P.bottomRightCorner(n, n) - G11;
    const Mat G21 = P.bottomLeftCorner(n, n);
    const Mat G22 = P.bottomRightCorner(n, n) - G21;
    const Mat E1 = h2.J_B.topRows(n) + h2.J_B.bottomRows(n);
    const Mat E2 = h2.J_B.bottomRows(n);
    const Mat K1 = h2.J_C.leftCols(n);
    const Mat K2 = h2.J_C.rightCols(n) - K1;
    auto inner = [](const Mat& X, const Mat& dX) { return X.cwiseProduct(dX).sum(); };
    Vec g(plant.design_size());
    for (int k = 0; k < plant.design_size(); ++k)
        g[k] = inner(G11, plant.A.d[k]) + inner(G12 * CK.transpose(), plant.B2.d[k]) +
               inner(B2.transpose() * G12 + D12.transpose() * K2, K.CK.d[k]) +
               inner(G21 * C2.transpose() + E2 * D21.transpose(), K.BK.d[k]) + inner(BK.transpose() * G21, plant.C2.d[k]) +
               inner(G22, K.AK.d[k]) + inner(E1, plant.B1.d[k]) + inner(BK.transpose() * E2, plant.D21.d[k]) +
               inner(K1, plant.C1.d[k]) + inner(K2 * CK.transpose(), plant.D12.d[k]);
    return g;
}

}  // namespace

TEST(ObserverClosedLoop, GradientEqualsTheDenseContraction) {
    // (n, nu, ny): m << n takes the low-rank coupling and thin products through X and Y; m > n/2
    // the dense coupling, the product Y X and (4 n < (nu + ny) nd) the dense G22 with the
    // controller's dA_K; plant dA zero (modal beam with point pairs) and not.
    struct Shape {
        long n, nu, ny;
    };
    for (const Shape s : {Shape{12, 2, 2}, Shape{5, 4, 3}, Shape{9, 1, 3}})
        for (const bool dA_nonzero : {false, true})
            for (const unsigned seed : {1u, 2u}) {
                const ObserverCase c = observer_case(s.n, s.nu, s.ny, 3, dA_nonzero, seed);
                double J_dense = 0.0;
                const Vec dense = dense_contraction(c.plant, c.K, J_dense);
                EvaluationRequest request;
                const Evaluation ev = evaluate_observer_closed_loop(c.plant, c.K, request);
                const Evaluation general = evaluate_closed_loop(close_loop(c.plant, c.K), request);
                SCOPED_TRACE(::testing::Message() << "n " << s.n << " nu " << s.nu << " ny " << s.ny << " dA "
                                                  << dA_nonzero << " seed " << seed);
                EXPECT_NEAR(ev.J, J_dense, 1e-13 * J_dense);
                ASSERT_EQ(ev.gradient.size(), dense.size());
                EXPECT_LT((ev.gradient - dense).norm(), 1e-12 * dense.norm());
                EXPECT_LT((ev.gradient - general.gradient).norm(), 1e-10 * general.gradient.norm());
            }
}

TEST(ObserverClosedLoop, ControllerHeldFixedKeepsItsZeroDerivatives) {
    // A controller held fixed while the plant moves (h2_optimal's envelope gradient): dA_K, dB_K,
    // dC_K = 0, so dA_K is not the derivative of A - B2 C_K + B_K C2; the gradient must still be
    // the dense contraction with the controller's own dA_K.
    // (10 states, 2 + 2 pairs, 2 variables): G22 only for the rest; (4, 3 + 3, 3): G22 throughout.
    for (const auto& [n, m, nd] : {std::tuple{10, 2, 2}, std::tuple{4, 3, 3}})
        for (const bool dA_nonzero : {false, true}) {
            ObserverCase c = observer_case(n, m, m, nd, dA_nonzero, 4);
            for (DMat* M : {&c.K.AK, &c.K.BK, &c.K.CK})
                for (Mat& d : M->d) d.setZero();
            double J_dense = 0.0;
            const Vec dense = dense_contraction(c.plant, c.K, J_dense);
            EvaluationRequest request;
            const Evaluation ev = evaluate_observer_closed_loop(c.plant, c.K, request);
            EXPECT_LT((ev.gradient - dense).norm(), 1e-12 * dense.norm()) << "n " << n << " dA " << dA_nonzero;
        }
}

TEST(ObserverClosedLoop, IgnoresNoPlantDerivative) {
    // Each piece alone (all other derivatives zero) must reach the gradient: a term dropped from
    // the thin contraction would show as a zero here where the general closed loop has none.
    const ObserverCase base = observer_case(8, 2, 2, 1, true, 3);
    EvaluationRequest request;
    for (int piece = 0; piece < 9; ++piece) {
        ObserverCase c = base;
        DMat* all[] = {&c.plant.A, &c.plant.B1, &c.plant.B2, &c.plant.C1, &c.plant.C2,
                       &c.plant.D12, &c.plant.D21, &c.K.BK, &c.K.CK};
        for (int i = 0; i < 9; ++i)
            if (i != piece) all[i]->d[0].setZero();
        c.K.AK.d[0] = c.plant.A.d[0] - c.plant.B2.d[0] * c.K.CK.value - c.plant.B2.value * c.K.CK.d[0] +
                      c.K.BK.d[0] * c.plant.C2.value + c.K.BK.value * c.plant.C2.d[0];
        const Evaluation ev = evaluate_observer_closed_loop(c.plant, c.K, request);
        const Evaluation general = evaluate_closed_loop(close_loop(c.plant, c.K), request);
        EXPECT_NEAR(ev.gradient[0], general.gradient[0], 1e-10 * std::abs(general.gradient[0])) << "piece " << piece;
        EXPECT_NE(general.gradient[0], 0.0) << "piece " << piece;
        // The same piece reaches the gradient of the gains (ObserverGains, dA_K implied).
        const Evaluation gains = evaluate_observer_closed_loop(c.plant, ObserverGains{c.K.BK, c.K.CK, nullptr}, request);
        EXPECT_NEAR(gains.gradient[0], general.gradient[0], 1e-10 * std::abs(general.gradient[0])) << "piece " << piece;
    }
}

namespace {
ObserverGains gains_of(const ControllerMatrices& K) { return {K.BK, K.CK, nullptr}; }
}  // namespace

TEST(ObserverClosedLoop, GainsGiveTheControllerMatricesResult) {
    // ObserverGains (A_K and dA_K implied, never formed) against ControllerMatrices holding them,
    // on the shapes of GradientEqualsTheDenseContraction: with thin products through X and Y, the
    // dense coupling, and (5, 4 + 3, 3) where the ControllerMatrices path contracts the dense G22
    // with the controller's dA_K while the gains take the pieces; and many variables and pairs on
    // a small plant as beam_modal 10 modes, 16 pairs (4 n < (nu + ny) nd).
    struct Shape {
        long n, nu, ny;
        int nd;
    };
    for (const Shape s : {Shape{12, 2, 2, 3}, Shape{5, 4, 3, 3}, Shape{9, 1, 3, 3}, Shape{10, 6, 6, 6}})
        for (const bool dA_nonzero : {false, true})
            for (const unsigned seed : {1u, 2u}) {
                const ObserverCase c = observer_case(s.n, s.nu, s.ny, s.nd, dA_nonzero, seed);
                SCOPED_TRACE(::testing::Message() << "n " << s.n << " nu " << s.nu << " ny " << s.ny << " nd " << s.nd
                                                  << " dA " << dA_nonzero << " seed " << seed);
                EvaluationRequest request;
                const Evaluation matrices = evaluate_observer_closed_loop(c.plant, c.K, request);
                const Evaluation gains = evaluate_observer_closed_loop(c.plant, gains_of(c.K), request);
                EXPECT_NEAR(gains.J, matrices.J, 1e-12 * matrices.J);
                ASSERT_EQ(gains.gradient.size(), matrices.gradient.size());
                EXPECT_LT((gains.gradient - matrices.gradient).norm(), 1e-12 * matrices.gradient.norm());
                EXPECT_EQ(gains.stability_margin, matrices.stability_margin);
                ASSERT_TRUE(gains.controller && gains.closed_loop);
                EXPECT_LT((gains.controller->A - c.K.AK.value).norm(), 1e-14 * c.K.AK.value.norm());
                EXPECT_EQ(gains.controller->B, c.K.BK.value);
                EXPECT_EQ(gains.controller->C, c.K.CK.value);
                EXPECT_LT((gains.closed_loop->A - matrices.closed_loop->A).norm(), 1e-14 * matrices.closed_loop->A.norm());
                request.gradient = false;
                const Evaluation J_only = evaluate_observer_closed_loop(c.plant, gains_of(c.K), request);
                EXPECT_EQ(J_only.J, gains.J);
                EXPECT_EQ(J_only.gradient.size(), 0);
            }
}

TEST(ObserverClosedLoop, GainsKeepTheContract) {
    // The rules of ControllerMatrices, named the same way, for gains that break them.
    const ObserverCase c = observer_case(6, 2, 2, 2, false, 5);
    EvaluationRequest request;
    auto message = [&](const ObserverGains& gains) {
        try {
            evaluate_observer_closed_loop(c.plant, gains, request);
        } catch (const Error& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    ObserverGains short_list = gains_of(c.K);
    short_list.CK.d.pop_back();
    EXPECT_NE(message(short_list).find("rule controller_matrices.derivatives"), std::string::npos) << message(short_list);
    EXPECT_NE(message(short_list).find("carry 2/1 derivatives (B_K/C_K)"), std::string::npos) << message(short_list);
    ObserverGains wrong_shape = gains_of(c.K);
    wrong_shape.BK.value = Mat::Zero(6, 3);
    EXPECT_NE(message(wrong_shape).find("rule controller_matrices.shape"), std::string::npos) << message(wrong_shape);
    ObserverGains wrong_derivative = gains_of(c.K);
    wrong_derivative.BK.d[1] = Mat::Zero(2, 2);
    EXPECT_NE(message(wrong_derivative).find("rule controller_matrices.derivative_shape"), std::string::npos)
        << message(wrong_derivative);
    ObserverGains other_size = gains_of(c.K);
    other_size.BK.value = Mat::Zero(5, 2);
    other_size.CK.value = Mat::Zero(2, 5);
    for (auto* d : {&other_size.BK.d, &other_size.CK.d}) d->clear();
    other_size.BK.d.assign(2, Mat::Zero(5, 2));
    other_size.CK.d.assign(2, Mat::Zero(2, 5));
    EXPECT_NE(message(other_size).find("the plant's state dimension"), std::string::npos) << message(other_size);
}

TEST(ObserverClosedLoop, GainsOfAnUnstableLoopAreWordedByTheGeneralPath) {
    // Gains that destabilize the loop: the same closed_loop_unstable as the ControllerMatrices
    // they stand for (the general path words it). C_K = -100 B2' makes A - B2 C_K = A + 100 B2 B2'
    // unstable.
    ObserverCase c = observer_case(6, 2, 2, 2, false, 6);
    c.K.CK.value = -100.0 * c.plant.B2.value.transpose();
    c.K.AK.value = c.plant.A.value - c.plant.B2.value * c.K.CK.value + c.K.BK.value * c.plant.C2.value;
    EvaluationRequest request;
    auto failure = [&](auto&& evaluate) {
        try {
            evaluate();
        } catch (const NumericalError& e) {
            return e.condition() + ": " + e.what();
        }
        return std::string("no error");
    };
    const std::string gains = failure([&] { evaluate_observer_closed_loop(c.plant, gains_of(c.K), request); });
    const std::string matrices = failure([&] { evaluate_observer_closed_loop(c.plant, c.K, request); });
    EXPECT_EQ(gains.rfind("closed_loop_unstable: ", 0), 0u) << gains;
    EXPECT_EQ(gains, matrices);
}

TEST(ObserverClosedLoop, ExactZeroTestOfSkippedDerivatives) {
    // The test that lets the gradient skip a derivative list (and block_diagonalize, the weighting
    // their products): true only when every entry is +-0; the smallest denormal, NaN or Inf
    // anywhere make the matrix nonzero.
    Mat M = Mat::Zero(5, 4);
    EXPECT_TRUE(detail::exactly_zero(M));
    M(3, 2) = -0.0;
    EXPECT_TRUE(detail::exactly_zero(M));
    EXPECT_TRUE(detail::exactly_zero(Mat()));
    for (const double v : {std::numeric_limits<double>::denorm_min(), -1e-300, std::numeric_limits<double>::quiet_NaN(),
                           std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()}) {
        M.setZero();
        M(4, 3) = v;
        EXPECT_FALSE(detail::exactly_zero(M)) << v;
        EXPECT_FALSE(detail::exactly_zero(M.block(2, 1, 3, 3))) << v;
        EXPECT_TRUE(detail::exactly_zero(M.block(0, 0, 4, 3))) << v;
    }
    // |x| summed past the largest double: the sum overflows to Inf, which is still nonzero.
    M.setZero();
    M(0, 0) = 1e308;
    M(4, 3) = -1e308;
    EXPECT_FALSE(detail::exactly_zero(M));
    M(1, 1) = std::numeric_limits<double>::max();
    EXPECT_FALSE(detail::exactly_zero(M));
}
