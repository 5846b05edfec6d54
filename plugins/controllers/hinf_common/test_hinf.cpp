// H-infinity common code: gamma_min against a closed form, Riccati equations, derivatives against
// central finite differences for the diagonal (low-authority) and exact methods, the diagonal
// solutions next to the exact ones, and bad input.
#include "hinf.hpp"
#include "hinf_internal.hpp"
#include "finite_difference.hpp"
#include "synthetic_plant.hpp"

#include "core/care_refinement.hpp"
#include "core/slicot.hpp"
#include "flexloc/engine/config.hpp"
#include "flexloc/engine/pipeline.hpp"
#include "flexloc/engine/plugin_host.hpp"
#include "flexloc/control.hpp"
#include "flexloc/errors.hpp"
#include "flexloc/modal.hpp"
#include "flexloc/weights.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

using namespace flexloc;
using test_support::fd_relative_error;
using test_support::scalar;
using test_support::synthetic_weights;

namespace {

GeneralizedPlant plant_at(const Vec& x, bool derivatives, double zeta = 0.01, const SignalWeights& w = synthetic_weights()) {
    return block_diagonalize(
        TransferFunctionWeighting(w).generalized_plant(test_support::synthetic_modal_plant(x, derivatives, 4, zeta)));
}

// One state x' = -a x + b w1 + u, z = [b x; u], y = x + w2: symmetric in (B1, C1), so X = Y and
// the coupling condition X < gamma binds. Putting X = gamma into the X-ARE
// -2 a X + b^2 - X^2 (1 - b^2 / gamma^2) = 0 gives gamma^2 + 2 a gamma - 2 b^2 = 0:
// gamma_opt = sqrt(a^2 + 2 b^2) - a (valid while a^2 + b^2 > b^4 / gamma^2, the X-ARE existence).
GeneralizedPlant scalar_plant(double a, double b) {
    GeneralizedPlant g;
    auto m = [](int r, int c, std::initializer_list<double> v) {
        Mat x(r, c);
        int i = 0;
        for (double e : v) x(i / c, i % c) = e, ++i;
        return DMat{x, {}};
    };
    g.A = m(1, 1, {-a});
    g.B1 = m(1, 2, {b, 0.0});
    g.B2 = m(1, 1, {1.0});
    g.C1 = m(2, 1, {b, 0.0});
    g.C2 = m(1, 1, {1.0});
    g.D11 = m(2, 2, {0.0, 0.0, 0.0, 0.0});
    g.D12 = m(2, 1, {0.0, 1.0});
    g.D21 = m(1, 2, {0.0, 1.0});
    g.D22 = m(1, 1, {0.0});
    g.blocks = {ModalBlock{0, 1, BlockOrigin::physical, 0}};
    g.block_diagonal = true;
    g.physical_states = 1;
    return g;
}

const Vec x0 = (Vec(2) << 0.3, 0.8).finished();
const Vec x1 = (Vec(2) << 0.55, 0.2).finished();

}  // namespace

class HinfMethods : public ::testing::TestWithParam<hinf::Method> {};

TEST_P(HinfMethods, GammaMinMatchesTheScalarClosedForm) {
    // For one state the diagonal Gramian is the exact one, so both methods must find gamma_opt.
    for (const auto& [a, b] : {std::pair{1.0, 1.0}, std::pair{0.5, 2.0}}) {
        const GeneralizedPlant g = scalar_plant(a, b);
        const hinf::ScaledPlant s = hinf::scale(g);
        const hinf::GammaMin gm = hinf::gamma_min(g, s, GetParam(), hinf::Parameters{}, false);
        const double expected = std::sqrt(a * a + 2 * b * b) - a;
        EXPECT_NEAR(gm.value, expected, 1e-10 * expected) << "a = " << a << ", b = " << b;
        EXPECT_EQ(gm.active, "coupling");
    }
}

TEST_P(HinfMethods, DerivativesMatchFiniteDifferences) {
    const hinf::Method method = GetParam();
    const hinf::Parameters p{};
    // Sensor noise 0.1: a well-scaled filter ARE (see HinfExact.* for 1e-5).
    auto plant_at = [](const Vec& y, bool d) { return ::plant_at(y, d, 0.01, synthetic_weights(0.4, 0.1)); };
    int objective_checks = 0;  // points where the J gradient was compared (must be at least one)
    for (const Vec& x : {x0, x1}) {
        const GeneralizedPlant g = plant_at(x, true);
        const hinf::ScaledPlant s = hinf::scale(g);
        const hinf::GammaMin gm = hinf::gamma_min(g, s, method, p, true);
        std::cout << "gamma_min " << gm.value << ", active condition " << gm.active << "\n";
        auto gmin_at = [&](const Vec& y) {
            const GeneralizedPlant gy = plant_at(y, false);
            return hinf::gamma_min(gy, hinf::scale(gy), method, p, false).value;
        };
        // Riccati solutions at a fixed gamma (the partial derivatives of (5.32)-(5.33)).
        const double gamma = p.gamma_factor * gm.value;
        hinf::Riccati r;
        ASSERT_TRUE(hinf::solve(g, s, method, gamma, r).ok());
        hinf::differentiate(g, s, method, r);
        auto riccati_at = [&](const Vec& y, double gam) {
            const GeneralizedPlant gy = plant_at(y, false);
            hinf::Riccati ry;
            hinf::solve(gy, hinf::scale(gy), method, gam, ry);
            return ry;
        };
        const double h = 1e-6 * gamma;
        const Mat fdXg = (riccati_at(x, gamma + h).X - riccati_at(x, gamma - h).X) / (2 * h);
        EXPECT_LT((fdXg - r.dX_dgamma).norm() / (fdXg.norm() + r.dX_dgamma.norm()), 1e-6);
        const Mat fdYg = (riccati_at(x, gamma + h).Y - riccati_at(x, gamma - h).Y) / (2 * h);
        EXPECT_LT((fdYg - r.dY_dgamma).norm() / (fdYg.norm() + r.dY_dgamma.norm()), 1e-6);
        for (int k = 0; k < 2; ++k) {
            EXPECT_LT(fd_relative_error([&](const Vec& y) { return riccati_at(y, gamma).X; }, x, k, r.dX[k]), 1e-6);
            EXPECT_LT(fd_relative_error([&](const Vec& y) { return riccati_at(y, gamma).Y; }, x, k, r.dY[k]), 1e-6);
        }
        // gamma_min and J: the exact design, where the coupling condition sets gamma_min (its
        // derivative is analytic there). The diagonal design does not stabilize this synthetic
        // plant, so its J is not checked here (an open gap, stated in the plugin's README).
        if (method != hinf::Method::exact || gm.active != "coupling") continue;
        ++objective_checks;
        EvaluationRequest req;
        const Evaluation ev = hinf::evaluate(g, method, p, req);
        EvaluationRequest value_only;
        value_only.gradient = false;
        for (int k = 0; k < 2; ++k) {
            EXPECT_LT(fd_relative_error([&](const Vec& y) { return scalar(gmin_at(y)); }, x, k, scalar(gm.d[k])), 1e-6)
                << "active condition " << gm.active;
            EXPECT_LT(fd_relative_error([&](const Vec& y) { return scalar(hinf::evaluate(plant_at(y, false), method, p, value_only).J); },
                                        x, k, scalar(ev.gradient[k])),
                      1e-6);
        }
        EXPECT_TRUE(ev.closed_loop_stable);
        EXPECT_NEAR(ev.scalars.at("gamma"), p.gamma_factor * ev.scalars.at("gamma_min"), 1e-12);
    }
    if (method == hinf::Method::exact) {
        EXPECT_GT(objective_checks, 0) << "no point with the coupling condition active";
    }
}

INSTANTIATE_TEST_SUITE_P(DiagonalAndExact, HinfMethods, ::testing::Values(hinf::Method::diagonal, hinf::Method::exact),
                         [](const auto& info) { return info.param == hinf::Method::diagonal ? "diagonal" : "exact"; });

namespace {

void expect_same_bits(const DMat& diagonal, const DMat& dense, const char* what) {
    EXPECT_TRUE(diagonal.value.cwiseEqual(dense.value).all()) << what;
    ASSERT_EQ(diagonal.d.size(), dense.d.size()) << what;
    for (std::size_t k = 0; k < dense.d.size(); ++k) EXPECT_TRUE(diagonal.d[k].cwiseEqual(dense.d[k]).all()) << what << " d" << k;
}

}  // namespace

TEST(HinfDiagonal, CentralClosedLoopOfDiagonalAresHasTheDenseProductsBits) {
    // The low-authority X, Y and their total derivatives are diagonal: central_closed_loop then
    // scales rows and columns instead of multiplying dense matrices, and must give the dense
    // products' bits (each entry is their one nonzero term, the scalar factors applied last).
    const hinf::Parameters p{};
    const GeneralizedPlant g = plant_at(x0, true, 0.01, synthetic_weights(0.4, 0.1));
    // At 7 states and more, Eigen multiplies these matrices by its GEMM kernel, which applies a
    // scalar factor to the finished sum as the scaling path does (below, coefficient by coefficient).
    ASSERT_GE(g.states(), 7);
    const hinf::ScaledPlant s = hinf::scale(g);
    const hinf::GammaMin gm = hinf::gamma_min(g, s, hinf::Method::diagonal, p, true);
    const double gamma = p.gamma_factor * gm.value;
    hinf::Riccati r;
    ASSERT_TRUE(hinf::solve(g, s, hinf::Method::diagonal, gamma, r).ok());
    hinf::differentiate(g, s, hinf::Method::diagonal, r);
    const Vec dgamma = p.gamma_factor * gm.d;
    std::vector<Mat> dX, dY;
    for (int k = 0; k < g.design_size(); ++k) {
        dX.push_back(r.dX[k] + r.dX_dgamma * dgamma[k]);
        dY.push_back(r.dY[k] + r.dY_dgamma * dgamma[k]);
    }
    ASSERT_GT(std::abs(dgamma[0]), 0.0);  // the gamma terms of dZ and dW are exercised
    const DClosedLoop scaled = hinf::central_closed_loop(g, s, gamma, r.X, r.Y, dX, dY, dgamma);
    const DClosedLoop dense = hinf::dense_central_closed_loop(g, s, gamma, r.X, r.Y, dX, dY, dgamma);
    expect_same_bits(scaled.A, dense.A, "A_e");
    expect_same_bits(scaled.B, dense.B, "B_e");
    expect_same_bits(scaled.C, dense.C, "C_e");
    expect_same_bits(scaled.D, dense.D, "D_e");
    ASSERT_TRUE(scaled.controller && dense.controller);
    EXPECT_TRUE(scaled.controller->A.cwiseEqual(dense.controller->A).all());
    EXPECT_TRUE(scaled.controller->B.cwiseEqual(dense.controller->B).all());
    EXPECT_TRUE(scaled.controller->C.cwiseEqual(dense.controller->C).all());
    // One off-diagonal entry in Y: the dense path, which gives a different loop.
    Mat Y = r.Y;
    Y(0, 1) = Y(1, 0) = 1e-3 * r.Y(0, 0);
    const DClosedLoop coupled = hinf::central_closed_loop(g, s, gamma, r.X, Y, dX, dY, dgamma);
    const DClosedLoop coupled_dense = hinf::dense_central_closed_loop(g, s, gamma, r.X, Y, dX, dY, dgamma);
    expect_same_bits(coupled.A, coupled_dense.A, "A_e with a coupled Y");
    EXPECT_FALSE(coupled.A.value.cwiseEqual(dense.A.value).all());
}

TEST(HinfExact, SolvesBothRiccatiEquationsAndTheNormIsBelowGamma) {
    // Small sensor noise makes the Y-ARE badly scaled (D21 D21' = noise^2), Table 6.2's 1e-5 most.
    for (double noise : {1e-2, 1e-3, 1e-5}) {
        const GeneralizedPlant g = plant_at(x0, false, 0.01, synthetic_weights(0.4, noise));
        const hinf::ScaledPlant s = hinf::scale(g);
        const hinf::GammaMin gm = hinf::gamma_min(g, s, hinf::Method::exact, hinf::Parameters{}, false);
        const double gamma = 1.01 * gm.value;
        hinf::Riccati r;
        ASSERT_TRUE(hinf::solve(g, s, hinf::Method::exact, gamma, r).ok());
        const Mat& A = g.A.value;
        const Mat& B1 = s.B1.value;
        const Mat& C1 = s.C1.value;
        const Mat Gx = s.B2.value * s.B2.value.transpose() - B1 * B1.transpose() / (gamma * gamma);
        const Mat Hy = s.C2.value.transpose() * s.C2.value - C1.transpose() * C1 / (gamma * gamma);
        const Mat resX = A.transpose() * r.X + r.X * A + C1.transpose() * C1 - r.X * Gx * r.X;  // (4.23)
        const Mat resY = A * r.Y + r.Y * A.transpose() + B1 * B1.transpose() - r.Y * Hy * r.Y;  // (4.24)
        // Residuals relative to the largest term of each equation (Y Hy Y is ~1/noise^2 times C2'C2).
        const double sizeX = (A.transpose() * r.X).norm() + (r.X * Gx * r.X).norm() + (C1.transpose() * C1).norm();
        const double sizeY = (A * r.Y).norm() + (r.Y * Hy * r.Y).norm() + (B1 * B1.transpose()).norm();
        EXPECT_LT(resX.norm(), 1e-10 * sizeX);
        EXPECT_LT(resY.norm(), 1e-10 * sizeY);
        EvaluationRequest req;
        req.gradient = false;
        req.report = true;
        const Evaluation ev = hinf::evaluate(g, hinf::Method::exact, hinf::Parameters{}, req);
        EXPECT_LT(ev.scalars.at("closed_loop_hinf"), ev.scalars.at("gamma")) << "noise " << noise;
        // Just above gamma_min the closed-loop norm comes close to gamma (the central controller is
        // nearly optimal): it cannot be below gamma_min.
        EXPECT_GE(ev.scalars.at("closed_loop_hinf"), ev.scalars.at("gamma_min") * (1 - 1e-6));
    }
}

namespace {

// SLICOT SB10FD on (A, [B1 B2], [C1; C2], [D11 D12; D21 D22]) at gamma: its own normalization
// (SB10PD) and Riccati solver (SB02RD), i.e. an implementation independent of hinf::solve.
// Returns INFO (0: admissible; 6, 7, 8: gamma too small) and the controller in AK.
int sb10fd(const Mat& A, const Mat& B, const Mat& C, const Mat& D, int ncon, int nmeas, double gamma, Mat* AK = nullptr) {
    using slicot::fortran_int;
    const fortran_int n = static_cast<fortran_int>(A.rows()), m = static_cast<fortran_int>(B.cols()),
                      np = static_cast<fortran_int>(C.rows());
    Mat a = A, b = B, c = C, d = D, ak(n, n), bk(n, nmeas), ck(ncon, n), dk(ncon, nmeas);
    const int q = std::max({m - ncon, ncon, np - nmeas, nmeas});
    // The documented upper bound on LDWORK.
    const long ldwork = 2L * q * (3 * q + 2 * n) +
                        std::max({1L, long(n + q) * (n + q + 6), long(q) * (q + std::max({n, q, 5}) + 1),
                                  2L * n * (n + 2 * q) + std::max(1L, std::max(4L * q * q + std::max(2L * q, 3L * n * n + std::max(2L * n * q, 10L * n * n + 12 * n + 5)),
                                                                                long(q) * (3 * n + 3 * q + std::max(2 * n, 4 * q + std::max(n, q)))))});
    std::vector<double> dwork(static_cast<size_t>(ldwork)), rcond(4);
    std::vector<fortran_int> iwork(static_cast<size_t>(std::max(2 * std::max({n, m - ncon, np - nmeas, ncon}), n * n)));
    std::vector<slicot::fortran_logical> bwork(static_cast<size_t>(2 * n));
    const fortran_int ldw = static_cast<fortran_int>(ldwork), lda = std::max(1, n), ldc = std::max(1, np),
                      ldck = std::max(1, ncon);
    const double tol = 0.0;
    fortran_int info = 0;
    sb10fd_(&n, &m, &np, &ncon, &nmeas, &gamma, a.data(), &lda, b.data(), &lda, c.data(), &ldc, d.data(), &ldc,
            ak.data(), &lda, bk.data(), &lda, ck.data(), &ldck, dk.data(), &ldck, rcond.data(), &tol, iwork.data(),
            dwork.data(), &ldw, bwork.data(), &info);
    if (AK) *AK = ak;
    return info;
}

int sb10fd(const GeneralizedPlant& g, double gamma) {
    Mat B(g.states(), g.B1.value.cols() + g.B2.value.cols()), C(g.C1.value.rows() + g.C2.value.rows(), g.states());
    B << g.B1.value, g.B2.value;
    C << g.C1.value, g.C2.value;
    Mat D(C.rows(), B.cols());
    D << g.D11.value, g.D12.value, g.D21.value, g.D22.value;
    return sb10fd(g.A.value, B, C, D, static_cast<int>(g.B2.value.cols()), static_cast<int>(g.C2.value.rows()), gamma);
}

}  // namespace

TEST(HinfExact, Sb10fdReproducesItsDocumentedExample) {
    // SLICOT's SB10FD example (libslicot-doc, SB10FD.dat/.res): n = 6, gamma = 15. Checks the
    // binding the gamma_min test below relies on.
    Mat A(6, 6), B(6, 5), C(5, 6), D(5, 5);
    A << -1, 0, 4, 5, -3, -2, -2, 4, -7, -2, 0, 3, -6, 9, -5, 0, 2, -1, -8, 4, 7, -1, -3, 0, 2, 5, 8, -9, 1, -4, 3, -5, 8, 0, 2, -6;
    B << -3, -4, -2, 1, 0, 2, 0, 1, -5, 2, -5, -7, 0, 7, -2, 4, -6, 1, 1, -2, -3, 9, -8, 0, 5, 1, -2, 3, -6, -2;
    C << 1, -1, 2, -4, 0, -3, -3, 0, 5, -1, 1, 1, -7, 5, 0, -8, 2, -2, 9, -3, 4, 0, 3, 7, 0, 1, -2, 1, -6, -2;
    D << 1, -2, -3, 0, 0, 0, 4, 0, 1, 0, 5, -3, -4, 0, 1, 0, 1, 0, 1, -3, 0, 0, 1, 7, 1;
    Mat AK;
    ASSERT_EQ(sb10fd(A, B, C, D, 2, 2, 15.0, &AK), 0);
    // First row of the printed AK (4 decimals).
    const double row[6] = {-2.8043, 14.7367, 4.6658, 8.1596, 0.0848, 2.5290};
    for (int j = 0; j < 6; ++j) EXPECT_NEAR(AK(0, j), row[j], 1e-4) << j;
}

TEST(HinfExact, GammaMinAgreesWithSb10fdAdmissibility) {
    // gamma_min of hinf::gamma_min against a bisection on SB10FD's verdict (INFO = 0 admissible,
    // 6-8 not). Where a Riccati existence condition sets gamma_min they agree to 1e-4 (measured:
    // to all printed digits). Where the coupling rho(XY) < gamma^2 sets it (noise 0.1 at x1) SB10FD
    // accepts gamma down to 2.2e-4 below ours (7.57037 against 7.57203): SB10FD's admissibility
    // test of the coupling is evidently looser than the strict inequality; ours matches the scalar
    // closed form above to 1e-10. That case is held to 5e-4 (open: see hinf_exact/README.md).
    for (double noise : {0.1, 1e-3})
        for (const Vec& x : {x0, x1}) {
            const GeneralizedPlant g = plant_at(x, false, 0.01, synthetic_weights(0.4, noise));
            const hinf::GammaMin gm = hinf::gamma_min(g, hinf::scale(g), hinf::Method::exact, hinf::Parameters{}, false);
            double lo = 0.5 * gm.value, hi = 2.0 * gm.value;
            ASSERT_NE(sb10fd(g, lo), 0) << "SB10FD accepts gamma = gamma_min / 2";
            ASSERT_EQ(sb10fd(g, hi), 0) << "SB10FD rejects gamma = 2 gamma_min";
            while (hi / lo - 1.0 > 1e-6) {
                const double mid = std::sqrt(lo * hi);
                const int info = sb10fd(g, mid);
                ASSERT_TRUE(info == 0 || info == 6 || info == 7 || info == 8) << "SB10FD INFO " << info;
                (info == 0 ? hi : lo) = mid;
            }
            std::cout << "noise " << noise << ": gamma_min " << gm.value << " (" << gm.active << "), SB10FD " << hi << "\n";
            EXPECT_NEAR(gm.value, hi, (gm.active == "coupling" ? 5e-4 : 1e-4) * hi) << "noise " << noise << ", active " << gm.active;
            if (gm.active == "coupling") {
                EXPECT_GE(gm.value, hi * (1 - 1e-9)) << "ours must not accept what SB10FD rejects";
            }
        }
}

TEST(HinfExact, BeamGradientNearTheFilterBumpIsACancellationOfTwoAccurateTerms) {
    // Issue 15 3b: check-gradient of beam_6_1_hinf.toml at x = (0.21, 0.58) gives 1e-5 norm-wise
    // (4e-5 in dJ/dx1), 1e-7 at x1 = 0.205 or 0.19 and at sensor noise 1e-4. Not the finite
    // differences (Ridders from steps 2e-3 .. 1e-4 and Richardson on h = 8e-5 .. 1e-5 agree on
    // -2.19137 +- 2e-5) and not gamma_min (its gradient agrees with differences to 1e-8): J has a
    // smooth bump at x1 ~ 0.2155 (+1.1 %, half-width ~1e-3, the filter Y grows 15-fold), and there
    // dJ/dx = dJ/dx|_gamma + dJ/dgamma * dgamma/dx is the small difference of two large terms.
    // Each is accurate to ~5e-8 (checked here); their cancellation (x380 in dJ/dx1) leaves
    // ~1e-5 in the sum, the same size as the gradient's change between single- and multi-threaded
    // BLAS (5e-5 absolute). hinf_exact/README.md, "The gradient near the filter bump".
    const engine::PluginHost host({std::string(FLEXLOC_BINARY_DIR) + "/lib/flexloc/plugins"});
    const engine::Case c =
        engine::load_case(engine::Config::load(std::string(FLEXLOC_SOURCE_DIR) + "/configs/thesis/beam_6_1_hinf.toml"), host);
    const Vec x = (Vec(2) << 0.21, 0.58).finished();
    EvaluationRequest with_gradient, value_only;
    value_only.gradient = false;
    const engine::PipelineResult base = engine::evaluate(c, x, with_gradient);
    const double gamma = base.evaluation.scalars.at("gamma");
    const Vec dgamma = (Vec(2) << base.evaluation.scalars.at("d_gamma_min_dx1"), base.evaluation.scalars.at("d_gamma_min_dx2")).finished() *
                       (gamma / base.evaluation.scalars.at("gamma_min"));
    // J and its gradient at fixed gamma (the controller's own dependence on x only).
    auto fixed_gamma = [&](const Vec& y, bool gradient, double g) {
        const GeneralizedPlant q = gradient ? base.plant : engine::evaluate(c, y, value_only).plant;
        const hinf::ScaledPlant sq = hinf::scale(q);
        hinf::Riccati r;
        EXPECT_TRUE(hinf::solve(q, sq, hinf::Method::exact, g, r).ok());
        std::vector<Mat> dX, dY;
        if (gradient) {
            hinf::differentiate(q, sq, hinf::Method::exact, r);
            dX = r.dX;
            dY = r.dY;
        }
        EvaluationRequest req;
        req.gradient = gradient;
        return evaluate_closed_loop(hinf::central_closed_loop(q, sq, g, r.X, r.Y, dX, dY, Vec::Zero(gradient ? 2 : 0)), req);
    };
    const Evaluation partial = fixed_gamma(x, true, gamma);
    for (int k = 0; k < 2; ++k) {
        // Richardson on central differences at h and h / 3 (their h^2 error is large here: J's
        // third derivative near the bump).
        auto central = [&](double h) {
            Vec xp = x, xm = x;
            xp[k] += h;
            xm[k] -= h;
            return (fixed_gamma(xp, false, gamma).J - fixed_gamma(xm, false, gamma).J) / (2 * h);
        };
        const double fd = (9.0 * central(1e-5) - central(3e-5)) / 8.0;
        EXPECT_NEAR(partial.gradient[k], fd, 1e-6 * std::abs(fd)) << "dJ/dx" << k + 1 << " at fixed gamma";  // measured 2-6e-8
    }
    // dJ/dgamma implied by each component of the total gradient, against differences in gamma.
    const double h = 1e-6 * gamma;
    const double dJ_dgamma = (fixed_gamma(x, false, gamma + h).J - fixed_gamma(x, false, gamma - h).J) / (2 * h);
    for (int k = 0; k < 2; ++k) {
        const double implied = (base.evaluation.gradient[k] - partial.gradient[k]) / dgamma[k];
        EXPECT_NEAR(implied, dJ_dgamma, 1e-6 * std::abs(dJ_dgamma)) << k;  // measured 4e-8
    }
    // The cancellation: |dJ/dx1|_gamma| ~ 840 against |dJ/dx1| ~ 2.19.
    EXPECT_GT(std::abs(partial.gradient[0]), 100.0 * std::abs(base.evaluation.gradient[0]));
}

namespace {

// The Sec. 6.1 beam at sensor noise 1e-5 (Table 6.2) evaluated at its start point without
// gradient: the plant as hinf_exact saw it and the evaluation's scalars (gamma, gamma_min).
engine::PipelineResult beam_hinf_at_start() {
    const engine::PluginHost host({std::string(FLEXLOC_BINARY_DIR) + "/lib/flexloc/plugins"});
    const engine::Case c =
        engine::load_case(engine::Config::load(std::string(FLEXLOC_SOURCE_DIR) + "/configs/thesis/beam_6_1_hinf.toml"), host);
    EvaluationRequest value_only;
    value_only.gradient = false;
    return engine::evaluate(c, c.x0, value_only);
}

// SB02OD's X of (4.23) at gamma (control::care on B = [B2 B1], R = diag(D12'D12, -gamma^2 I)), as
// every verdict solved it before branch hinf6, and that X refined by Newton.
struct Sb02odX {
    Mat X, refined;
};
Sb02odX sb02od_x(const hinf::ScaledPlant& s, double gamma) {
    const int nw = static_cast<int>(s.B1.value.cols());
    Mat Bx(s.A.value.rows(), s.B2_unscaled.cols() + nw);
    Bx << s.B2_unscaled, s.B1.value;
    Mat Rx = Mat::Zero(Bx.cols(), Bx.cols());
    Rx.topLeftCorner(s.R1.rows(), s.R1.cols()) = s.R1;
    Rx.bottomRightCorner(nw, nw) = -gamma * gamma * Mat::Identity(nw, nw);
    Sb02odX out;
    out.X = control::care(s.A.value, Bx, s.C1.value.transpose() * s.C1.value, Rx, Mat());
    out.refined = control::refine_care(s.A.value, s.B2.value, s.B1.value / gamma, s.C1.value.transpose(), out.X).X;
    return out;
}

// SB02OD's solution of the filter ARE (4.24) at gamma as hinf::solve asks for it (margin factor
// 1), and Newton from it (main's final-design path before session 12).
struct Sb02odY {
    Mat Y;
    control::CareRefinement refined;
};
Sb02odY sb02od_y(const hinf::ScaledPlant& s, double gamma) {
    const Mat At = s.A.value.transpose();
    const int nz = static_cast<int>(s.C1.value.rows());
    Mat By(At.rows(), s.C2_unscaled.rows() + nz);
    By << s.C2_unscaled.transpose(), s.C1.value.transpose();
    Mat Ry = Mat::Zero(By.cols(), By.cols());
    Ry.topLeftCorner(s.R2.rows(), s.R2.cols()) = s.R2;
    Ry.bottomRightCorner(nz, nz) = -gamma * gamma * Mat::Identity(nz, nz);
    Sb02odY out;
    out.Y = control::care(At, By, s.B1.value * s.B1.value.transpose(), Ry, Mat(), 1.0);
    out.refined = control::refine_care(At, s.C2.value.transpose(), s.C1.value.transpose() / gamma, s.B1.value, out.Y);
    return out;
}

// A synthetic plant whose filter ARE sets gamma_min (noise 1e-3), and a gamma 1 % below it where
// no stabilizing Y exists.
struct BelowTheYBound {
    GeneralizedPlant plant;
    hinf::ScaledPlant s;
    double gamma = 0.0;
    std::string active;
};
BelowTheYBound below_the_y_bound() {
    BelowTheYBound out{plant_at(x0, false, 0.01, synthetic_weights(0.4, 1e-3)), {}, 0.0, {}};
    out.s = hinf::scale(out.plant);
    const hinf::GammaMin gm = hinf::gamma_min(out.plant, out.s, hinf::Method::exact, hinf::Parameters{}, false);
    out.active = gm.active;
    out.gamma = 0.99 * gm.value;
    return out;
}

}  // namespace

TEST(HinfExact, RefinedBeamAresMatchTheLongDoubleReference) {
    // control::refine_care on the Sec. 6.1 beam's AREs at sensor noise 1e-5 (Table 6.2) from
    // SB02OD's solutions, at the design gamma of x0: Newton steps on double Schur forms with
    // long-double residuals (the default) against every step on a long-double Schur form (the
    // reference). The filter ARE's closed loop has ||A - G Y|| ~ 1e9 and a slow pole at -4.8e-5.
    const engine::PipelineResult base = beam_hinf_at_start();
    const double gamma = base.evaluation.scalars.at("gamma");
    const hinf::ScaledPlant s = hinf::scale(base.plant);
    hinf::Riccati start;
    ASSERT_TRUE(hinf::solve(base.plant, s, hinf::Method::exact, gamma, start, hinf::Accuracy::verdict).ok());
    const Mat& A = s.A.value;
    struct Are {
        const char* name;
        Mat A, P, N, M, X0;
    };
    const Are ares[] = {{"X", A, s.B2.value, s.B1.value / gamma, s.C1.value.transpose(), start.X},
                        {"Y", A.transpose(), s.C2.value.transpose(), s.C1.value.transpose() / gamma, s.B1.value, start.Y}};
    for (const Are& e : ares) {
        control::detail::CareNewtonOptions reference_options;
        reference_options.double_steps = false;
        control::detail::CareRefinementWork fast_work, reference_work;
        const control::CareRefinement fast = control::detail::refine_care(e.A, e.P, e.N, e.M, e.X0, 16, {}, &fast_work);
        const control::CareRefinement reference =
            control::detail::refine_care(e.A, e.P, e.N, e.M, e.X0, 16, reference_options, &reference_work);
        ASSERT_TRUE(fast.start_stabilizing && reference.start_stabilizing) << e.name;
        // No long-double Schur form (the final judgment on a double one, reused by
        // care_derivatives) instead of one per step (measured 3 and 8 for X and Y; double: 1 and
        // 3, plus the final one); the double steps were not repeated.
        EXPECT_FALSE(fast_work.repeated_in_long_double) << e.name;
        EXPECT_EQ(fast_work.long_double_factorizations, 0) << e.name;
        EXPECT_GT(reference_work.long_double_factorizations, 1) << e.name;
        // The same solution (measured: identical X; Y 7e-14 apart), both at the residual floor
        // (Y: 2.5e-17 and 1.9e-17 relative to the terms; SB02OD's start 3.6e-6).
        EXPECT_LT((fast.X - reference.X).norm(), 1e-12 * reference.X.norm()) << e.name;
        EXPECT_LT(fast.residual, 1e-16) << e.name;
        EXPECT_LT(reference.residual, 1e-16) << e.name;
        // Stabilizing, judged independently (Eigen's eigenvalues of A - G X in long double), with
        // the same slow pole as the reference.
        auto abscissa = [&](const Mat& X) {
            using LMat = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;
            const LMat p = e.P.cast<long double>(), n = e.N.cast<long double>(), x = X.cast<long double>();
            const LMat closed = e.A.cast<long double>() - (p * p.transpose() - n * n.transpose()) * x;
            return static_cast<double>(Eigen::EigenSolver<LMat>(closed, false).eigenvalues().real().maxCoeff());
        };
        const double fast_abscissa = abscissa(fast.X), reference_abscissa = abscissa(reference.X);
        EXPECT_LT(fast_abscissa, 0.0) << e.name;
        EXPECT_NEAR(fast_abscissa, reference_abscissa, 1e-6 * std::abs(reference_abscissa)) << e.name;
    }
}

TEST(HinfExact, FinalXAreByNewtonFromTheBalancedHamiltonianEqualsSb02mdsAndFallsBack) {
    // The final design's X-ARE (4.23) on the Sec. 6.1 beam (sensor noise 1e-5, Table 6.2) at the
    // design gamma: Newton from the balanced Hamiltonian's X side by side with Newton from SB02MD's
    // (the final X before) and from SB02OD's; below the X-ARE's bound neither Hamiltonian has a
    // solution, and solve names the X-ARE from SB02OD.
    const engine::PipelineResult base = beam_hinf_at_start();
    const double gamma = base.evaluation.scalars.at("gamma"), gamma_min = base.evaluation.scalars.at("gamma_min");
    const hinf::ScaledPlant s = hinf::scale(base.plant);
    const hinf::detail::NewtonFromStart balanced = hinf::detail::refined_x_from_x_start_solvers(s, gamma);
    const hinf::detail::NewtonFromStart from_sb02md = hinf::detail::refined_x_from_sb02md(s, gamma);
    ASSERT_TRUE(balanced.accepted);
    ASSERT_TRUE(from_sb02md.accepted);
    const Mat &X = balanced.newton.X, &start = balanced.start, &sb02md = from_sb02md.newton.X;
    const Mat reference = sb02od_x(s, gamma).refined;
    const double sb02md_distance = (X - sb02md).norm() / sb02md.norm(), sb02od_distance = (X - reference).norm() / reference.norm();
    EXPECT_LT(sb02md_distance, 1e-13);
    EXPECT_LT(sb02od_distance, 1e-13);
    // The unrefined start is the verdict's X.
    Mat verdict_x;
    ASSERT_TRUE(hinf::detail::x_from_balanced_hamiltonian(s, gamma, verdict_x));
    EXPECT_TRUE((start.array() == verdict_x.array()).all());
    hinf::Riccati r;
    ASSERT_TRUE(hinf::solve(base.plant, s, hinf::Method::exact, gamma, r).ok());
    EXPECT_TRUE((r.X.array() == X.array()).all());
    // Below gamma_min (the X-ARE bound on this beam) no stabilizing X exists.
    const double below = 0.9 * gamma_min;
    const hinf::detail::NewtonFromStart none = hinf::detail::refined_x_from_x_start_solvers(s, below);
    EXPECT_FALSE(none.accepted);
    EXPECT_EQ(none.start.size(), 0);
    const hinf::Check failed = hinf::solve(base.plant, s, hinf::Method::exact, below, r);
    EXPECT_EQ(failed.kind, "x_are") << failed.message;
    EXPECT_NE(failed.message.find("X-ARE (4.23)"), std::string::npos) << failed.message;
}

TEST(HinfExact, VerdictXAreFromTheBalancedHamiltonianAgreesWithSb02mdAndFallsBack) {
    // A verdict's X-ARE (4.23) on the Sec. 6.1 beam (sensor noise 1e-5) just above gamma_min, where
    // gamma_min's confirming verdict is asked (the X-ARE's bound (1 + 1e-6): the Hamiltonian's
    // eigenvalue pair closest to the imaginary axis): the balanced Hamiltonian's X side by side
    // with SB02MD's (the verdicts' X before) and SB02OD's; below the bound neither Hamiltonian
    // finds one and the verdict is SB02OD's, which names the X-ARE.
    const engine::PipelineResult base = beam_hinf_at_start();
    const double gamma_min = base.evaluation.scalars.at("gamma_min"), gamma = gamma_min * (1.0 + 1e-6);
    const hinf::ScaledPlant s = hinf::scale(base.plant);
    Mat X, sb02md;
    ASSERT_TRUE(hinf::detail::x_from_balanced_hamiltonian(s, gamma, X));
    ASSERT_TRUE(hinf::detail::x_from_hamiltonian(s, gamma, sb02md));
    const Sb02odX od = sb02od_x(s, gamma);
    const Mat &sb02od = od.X, &reference = od.refined;
    // Near the bound X is ill conditioned (the Hamiltonian's closest pair to the imaginary axis
    // sets its stable subspace's accuracy): measured 5.4e-9 relative from the Newton-refined
    // solution for the balanced Hamiltonian, 1.12e-9 for SB02MD and 1.09e-9 for SB02OD. A verdict
    // only asks whether X exists, X >= 0 and rho(X Y) < gamma^2; all three are well inside the
    // 1e-8 SB02MD was held to.
    const double balanced_error = (X - reference).norm() / reference.norm(),
                 sb02md_error = (sb02md - reference).norm() / reference.norm(),
                 sb02od_error = (sb02od - reference).norm() / reference.norm();
    EXPECT_LT(balanced_error, 1e-8);
    EXPECT_LT(sb02md_error, 1e-8);
    EXPECT_LT(sb02od_error, 1e-8);
    hinf::Riccati r;
    const hinf::Check verdict = hinf::solve(base.plant, s, hinf::Method::exact, gamma, r, hinf::Accuracy::verdict);
    ASSERT_TRUE(verdict.ok()) << verdict.message;
    EXPECT_TRUE((r.X.array() == X.array()).all());
    const double below = 0.9 * gamma_min;
    Mat none;
    EXPECT_FALSE(hinf::detail::x_from_balanced_hamiltonian(s, below, none));
    EXPECT_FALSE(hinf::detail::x_from_hamiltonian(s, below, none));
    EXPECT_FALSE(hinf::detail::x_start(s, below, none));
    const hinf::Check failed = hinf::solve(base.plant, s, hinf::Method::exact, below, r, hinf::Accuracy::verdict);
    EXPECT_EQ(failed.kind, "x_are") << failed.message;
    EXPECT_NE(failed.message.find("SB02OD"), std::string::npos) << failed.message;
}

TEST(HinfExact, VerdictFilterAreFromTheBalancedHamiltonianAndFallsBack) {
    // A verdict's filter ARE (4.24) on the Sec. 6.1 beam (sensor noise 1e-5: R = D21 D21' = 1e-10)
    // just above gamma_min: the balanced Hamiltonian's Y against SB02OD's, both against the
    // Newton-refined solution; then a plant whose Y-ARE sets gamma_min (synthetic, noise 1e-3):
    // below it the balanced Hamiltonian finds none and the verdict is SB02OD's, which names it.
    const engine::PipelineResult base = beam_hinf_at_start();
    const double gamma = base.evaluation.scalars.at("gamma_min") * (1.0 + 1e-6);
    const hinf::ScaledPlant s = hinf::scale(base.plant);
    const Mat At = s.A.value.transpose();
    const Mat &B1 = s.B1.value, &C1 = s.C1.value, &C2 = s.C2.value;
    const Mat G = C2.transpose() * C2 - C1.transpose() * C1 / (gamma * gamma);
    const Mat Y = control::care_balanced_hamiltonian(At, G, B1 * B1.transpose(), 1.0);
    // SB02MD on the same Hamiltonian (one scalar scaling of G, ||G|| ~ 5e16) finds no solution.
    EXPECT_THROW(control::care(At, G, B1 * B1.transpose()), NumericalError);
    const Sb02odY from_sb02od = sb02od_y(s, gamma);
    const Mat &sb02od = from_sb02od.Y, &reference = from_sb02od.refined.X;
    const double balanced_error = (Y - reference).norm() / reference.norm(),
                 sb02od_error = (sb02od - reference).norm() / reference.norm();
    // Measured: 6.6e-9 and 1.7e-5 relative.
    EXPECT_LT(balanced_error, 1e-7);
    EXPECT_LT(balanced_error, sb02od_error);
    hinf::Riccati r;
    const hinf::Check verdict = hinf::solve(base.plant, s, hinf::Method::exact, gamma, r, hinf::Accuracy::verdict);
    ASSERT_TRUE(verdict.ok()) << verdict.message;
    EXPECT_TRUE((r.Y.array() == Y.array()).all());
    // The fallback.
    const BelowTheYBound b = below_the_y_bound();
    ASSERT_EQ(b.active, "y_are");
    const hinf::ScaledPlant& sg = b.s;
    const double below = b.gamma;
    const Mat Gg = sg.C2.value.transpose() * sg.C2.value - sg.C1.value.transpose() * sg.C1.value / (below * below);
    EXPECT_THROW(control::care_balanced_hamiltonian(sg.A.value.transpose(), Gg, sg.B1.value * sg.B1.value.transpose(), 1.0),
                 NumericalError);
    const hinf::Check failed = hinf::solve(b.plant, sg, hinf::Method::exact, below, r, hinf::Accuracy::verdict);
    EXPECT_EQ(failed.kind, "y_are") << failed.message;
    EXPECT_NE(failed.message.find("SB02OD"), std::string::npos) << failed.message;
}

TEST(HinfExact, FinalFilterAreByNewtonFromTheBalancedHamiltonianAndFallsBack) {
    // The final design's filter ARE (4.24) on the Sec. 6.1 beam (sensor noise 1e-5) at the design
    // gamma: Newton from the balanced Hamiltonian's Y against Newton from SB02OD's (main's path).
    // Both are refined to refine_care's floor; their difference is the start-dependent last bits
    // of a Y whose near-null directions are conditioned ~1e9 (measured 2e-11 relative; J of either
    // is ~1e-11 from an mpmath reference, docs/performance.md "Issue 13, session 12").
    const engine::PipelineResult base = beam_hinf_at_start();
    const double gamma = base.evaluation.scalars.at("gamma");
    const hinf::ScaledPlant s = hinf::scale(base.plant);
    const Mat At = s.A.value.transpose();
    const Mat &B1 = s.B1.value, &C1 = s.C1.value, &C2 = s.C2.value;
    const hinf::detail::NewtonFromStart balanced = hinf::detail::refined_y_from_balanced_hamiltonian(s, gamma);
    ASSERT_TRUE(balanced.accepted);
    const Mat& Y = balanced.newton.X;
    const control::CareRefinement from_sb02od = sb02od_y(s, gamma).refined;
    ASSERT_TRUE(from_sb02od.start_stabilizing);
    EXPECT_LT((Y - from_sb02od.X).norm() / from_sb02od.X.norm(), 1e-9);
    const control::CareRefinement again = control::refine_care(At, C2.transpose(), C1.transpose() / gamma, B1, Y);
    EXPECT_LT(again.residual, 1e-12);
    hinf::Riccati r;
    const hinf::Check design = hinf::solve(base.plant, s, hinf::Method::exact, gamma, r, hinf::Accuracy::refined);
    ASSERT_TRUE(design.ok()) << design.message;
    EXPECT_TRUE((r.Y.array() == Y.array()).all());
    // The fallback: below the Y-ARE's bound of a plant where it sets gamma_min (noise 1e-3) the
    // balanced Hamiltonian gives no start, and SB02OD names the failure.
    const BelowTheYBound b = below_the_y_bound();
    ASSERT_EQ(b.active, "y_are");
    const hinf::detail::NewtonFromStart none = hinf::detail::refined_y_from_balanced_hamiltonian(b.s, b.gamma);
    EXPECT_FALSE(none.accepted);
    EXPECT_EQ(none.start.size(), 0);
    const hinf::Check failed = hinf::solve(b.plant, b.s, hinf::Method::exact, b.gamma, r, hinf::Accuracy::refined);
    EXPECT_EQ(failed.kind, "y_are") << failed.message;
    EXPECT_NE(failed.message.find("SB02OD"), std::string::npos) << failed.message;
}

TEST(HinfExact, FinalDesignWhereNewtonIsRefusedRefinesTheVerdictsSolutions) {
    // The Sec. 6.1 beam with 40 modes (sensor noise 1e-5): SB02OD finds no stabilizing filter ARE
    // (4.24) solution just above gamma_min (nor does the long-double Hamiltonian it retries with),
    // while the balanced Hamiltonian does (HinfCases.BeamWithManyModesIsSolvedAfterBoundedWork).
    // With Newton's acceptance residual at 0 every refined_* start is refused: the final design
    // must then repair the unrefined balanced solutions the confirming verdict accepted at this
    // gamma (the refused Newton result, judged at 1e-10; the mirror; the long-double Hamiltonian)
    // before SB02OD, which would end in y_are.
    const engine::PluginHost host({std::string(FLEXLOC_BINARY_DIR) + "/lib/flexloc/plugins"});
    engine::Config config = engine::Config::load(std::string(FLEXLOC_SOURCE_DIR) + "/configs/thesis/beam_6_1_hinf.toml");
    config.apply_override("structure.modes=40");
    const engine::Case c = engine::load_case(config, host);
    EvaluationRequest value_only;
    value_only.gradient = false;
    const engine::PipelineResult base = engine::evaluate(c, c.x0, value_only);
    const hinf::ScaledPlant s = hinf::scale(base.plant);
    // gamma_min's confirming verdict's gamma (the X-ARE's bound (1 + 1e-6)), where SB02OD fails
    // (measured: also at 1.001 and 1.1 times gamma_min; at the design gamma, 1.01 times, it solves).
    const double gamma = base.evaluation.scalars.at("gamma_min") * (1.0 + 1e-6);
    hinf::Riccati verdict, accepted;
    ASSERT_TRUE(hinf::solve(base.plant, s, hinf::Method::exact, gamma, verdict, hinf::Accuracy::verdict).ok());
    ASSERT_TRUE(hinf::solve(base.plant, s, hinf::Method::exact, gamma, accepted).ok());
    EXPECT_THROW(sb02od_y(s, gamma), NumericalError);
    hinf::Riccati retried;
    {
        const hinf::detail::AcceptanceResidualsOverride refuse_newton({.newton = 0.0, .repaired = 1e-10});
        const hinf::detail::NewtonFromStart y = hinf::detail::refined_y_from_balanced_hamiltonian(s, gamma);
        ASSERT_FALSE(y.accepted);
        ASSERT_GT(y.start.size(), 0);
        const hinf::detail::NewtonFromStart x = hinf::detail::refined_x_from_x_start_solvers(s, gamma);
        ASSERT_FALSE(x.accepted);
        ASSERT_GT(x.start.size(), 0);
        const hinf::Check design = hinf::solve(base.plant, s, hinf::Method::exact, gamma, retried);
        ASSERT_TRUE(design.ok()) << design.kind << ": " << design.message;
    }
    // With the repairs refused as well, SB02OD is the last resort; it has no filter solution here,
    // and the message names both starts tried.
    {
        const hinf::detail::AcceptanceResidualsOverride refuse_all({.newton = 0.0, .repaired = 0.0});
        hinf::Riccati last_resort;
        const hinf::Check failed = hinf::solve(base.plant, s, hinf::Method::exact, gamma, last_resort);
        EXPECT_EQ(failed.kind, "y_are") << failed.message;
        EXPECT_NE(failed.message.find("Newton from the Hamiltonian's solution refused"), std::string::npos) << failed.message;
        EXPECT_NE(failed.message.find("long-double Hamiltonian"), std::string::npos) << failed.message;
        EXPECT_NE(failed.message.find("SB02OD"), std::string::npos) << failed.message;
    }
    EXPECT_EQ(hinf::detail::acceptance_residuals().newton, 1e-12);  // the overrides are gone
    // Newton from the same starts, so the same solutions.
    EXPECT_LT((retried.X - accepted.X).norm(), 1e-12 * accepted.X.norm());
    EXPECT_LT((retried.Y - accepted.Y).norm(), 1e-12 * accepted.Y.norm());
    EXPECT_EQ(retried.rho, accepted.rho);
}

TEST(HinfExact, FinalDesignFallsBackToSb02odWhereTheHamiltonianStartsAreRefused) {
    // The Sec. 6.1 beam at the design gamma with every Hamiltonian start refused (Newton's and its
    // repairs' acceptance residuals at 0): SB02OD stays the final design's last resort, its
    // solution refined by Newton as before the Hamiltonian starts (the same bits as Newton from
    // SB02OD's X and Y called here).
    const engine::PipelineResult base = beam_hinf_at_start();
    const double gamma = base.evaluation.scalars.at("gamma");
    const hinf::ScaledPlant s = hinf::scale(base.plant);
    const Mat from_sb02od_x = sb02od_x(s, gamma).refined;
    const control::CareRefinement from_sb02od_y = sb02od_y(s, gamma).refined;
    ASSERT_TRUE(from_sb02od_y.start_stabilizing);
    hinf::Riccati accepted, last_resort;
    ASSERT_TRUE(hinf::solve(base.plant, s, hinf::Method::exact, gamma, accepted).ok());
    {
        const hinf::detail::AcceptanceResidualsOverride refuse_all({.newton = 0.0, .repaired = 0.0});
        const hinf::Check design = hinf::solve(base.plant, s, hinf::Method::exact, gamma, last_resort);
        ASSERT_TRUE(design.ok()) << design.kind << ": " << design.message;
    }
    EXPECT_TRUE((last_resort.X.array() == from_sb02od_x.array()).all());
    EXPECT_TRUE((last_resort.Y.array() == from_sb02od_y.X.array()).all());
    EXPECT_FALSE((last_resort.X.array() == accepted.X.array()).all());  // not the Hamiltonian's solution
}

namespace {

// A'X + XA - X P P' X = 0 (Q = 0), whose X = 0 leaves A_c = A: A has one wrong-side real
// eigenvalue (0.5), one pair (0.2 +- 3i) or two real ones (0.5, 0.4).
const Mat repair_p = (Mat(3, 2) << 1.0, 0.2, -0.3, 0.8, 0.5, 0.4).finished();
const Mat one_real_wrong_side = (Mat(3, 3) << 0.5, 1.0, 0.3, 0.0, -2.0, 0.7, 0.0, 0.0, -1.0).finished();
const Mat one_pair_wrong_side = (Mat(3, 3) << 0.2, 3.0, 0.4, -3.0, 0.2, -0.5, 0.0, 0.0, -1.5).finished();
const Mat two_wrong_side = (Mat(3, 3) << 0.5, 1.0, 0.3, 0.0, 0.4, 0.7, 0.0, 0.0, -1.0).finished();

// That ARE as final_fallback takes it: Newton's form (P, N empty, M = 0) and SB02OD's (B, Q = 0,
// R = I). On this small ARE Newton from every start reaches the same bits, so a test tells the
// tiers apart by making the later ones fail: `sb02od_b` = 0 (not stabilizable) fails the
// long-double Hamiltonian and SB02OD, a huge `sb02od_margin` (SB02OD's closed-loop margin,
// max Re < -margin eps ||A_c||) only SB02OD.
struct RepairAre {
    Mat A, sb02od_b = repair_p;
    double sb02od_margin = 100.0;
    Mat N, M = Mat::Zero(3, 1), Q = Mat::Zero(3, 3), R = Mat::Identity(2, 2);
    hinf::detail::FinalAre final_are() const {
        return {"x_are", "x_psd", "X-ARE (4.23)", A, repair_p, N, M, sb02od_b, Q, R, sb02od_margin};
    }
    control::CareRefinement newton_from(const Mat& start) const { return control::refine_care(A, repair_p, N, M, start); }
    Mat reference() const { return control::care(A, repair_p, Q, R, Mat()); }
};

}  // namespace

TEST(HinfRepair, MirroredStartIsTheStabilizingSolution) {
    // A'X + XA - X P P' X = 0 (Q = 0): X = 0 solves it with A_c = A; A has one wrong-side real
    // eigenvalue (0.5) or one pair (0.2 +- 3i). The mirrored start must solve the same equation
    // with that eigenvalue moved to -mu and the others kept, i.e. be the stabilizing solution
    // (SB02OD's through control::care).
    const Mat& P = repair_p;
    for (const Mat& A : {one_real_wrong_side, one_pair_wrong_side}) {
        const Mat X = hinf::detail::mirrored_start(A, P, Mat(), Mat::Zero(3, 3));
        ASSERT_EQ(X.rows(), 3);
        const Mat residual = A.transpose() * X + X * A - X * P * P.transpose() * X;
        EXPECT_LT(residual.norm(), 1e-13 * (1.0 + X.norm()));
        Eigen::VectorXcd before = Eigen::EigenSolver<Mat>(A).eigenvalues();
        Eigen::VectorXcd after = Eigen::EigenSolver<Mat>(A - P * P.transpose() * X).eigenvalues();
        for (auto& l : before) l = std::complex<double>(-std::abs(l.real()), std::abs(l.imag()));
        for (auto& l : after) l = std::complex<double>(l.real(), std::abs(l.imag()));
        auto by_value = [](std::complex<double> a, std::complex<double> b) { return a.real() < b.real() || (a.real() == b.real() && a.imag() < b.imag()); };
        std::sort(before.begin(), before.end(), by_value);
        std::sort(after.begin(), after.end(), by_value);
        EXPECT_LT((before - after).norm(), 1e-12) << before.transpose() << " / " << after.transpose();
        const Mat reference = control::care(A, P, Mat::Zero(3, 3), Mat::Identity(2, 2), Mat());
        EXPECT_LT((X - reference).norm(), 1e-10 * reference.norm());
    }
    // Two wrong-side eigenvalues (here all of A's) are not repaired: empty.
    EXPECT_EQ(hinf::detail::mirrored_start(two_wrong_side, P, Mat(), Mat::Zero(3, 3)).size(), 0);
}

TEST(HinfRepair, FinalFallbackTakesNewtonFromTheMirroredStartWhereTheStartIsNotStabilizing) {
    // final_fallback's mirror tier: the Hamiltonian start X = 0 is not stabilizing, so Newton from
    // it is refused (start_stabilizing false); Newton from its mirror is kept. The SB02OD form is
    // given B = 0, so neither the long-double Hamiltonian nor SB02OD can produce a solution: the
    // design succeeds only through the mirror.
    for (const Mat& A : {one_real_wrong_side, one_pair_wrong_side}) {
        RepairAre are;
        are.A = A;
        are.sb02od_b = Mat::Zero(3, 2);
        const Mat start = Mat::Zero(3, 3);
        const control::CareRefinement refused = are.newton_from(start);
        ASSERT_FALSE(refused.start_stabilizing);
        Mat X;
        hinf::Check c;
        ASSERT_TRUE(hinf::detail::final_fallback(are.final_are(), 1.0, {start, refused, false}, X, c)) << c.message;
        EXPECT_TRUE(c.ok());
        const Mat reference = are.reference();
        EXPECT_LT((X - reference).norm(), 1e-10 * reference.norm());
        EXPECT_TRUE((X.array() == are.newton_from(hinf::detail::mirrored_start(A, repair_p, Mat(), start)).X.array()).all());
        // With the repairs' bar at 0 the mirror is refused too, and the failure names each start.
        const hinf::detail::AcceptanceResidualsOverride refuse_repairs({.newton = 0.0, .repaired = 0.0});
        Mat none;
        EXPECT_FALSE(hinf::detail::final_fallback(are.final_are(), 2.5, {start, refused, false}, none, c));
        EXPECT_EQ(c.kind, "x_are");
        for (const char* named : {"X-ARE (4.23) at gamma = 2.5", "start not stabilizing", "its mirror refused or not applicable",
                                  "the long-double Hamiltonian: ", "SB02OD: "})
            EXPECT_NE(c.message.find(named), std::string::npos) << named << " in " << c.message;
    }
}

TEST(HinfRepair, FinalFallbackTakesNewtonFromTheLongDoubleHamiltonianAfterTheHamiltonianStart) {
    // final_fallback's long-double tier after a Hamiltonian start, (1) one not stabilizing whose
    // mirror does not apply (two wrong-side eigenvalues) and (2) a stabilizing one (the solution
    // times 1.001) whose Newton is refused at the repaired bar: a refinement stalled at residual
    // 1e-6, written by hand (final_fallback only reads it; the mirror is not tried). SB02OD's
    // margin factor is set out of reach (1e20: every attempt of control::care, its long-double
    // retry included, refuses closed-loop poles at -0.2..-2; measured accepted still at 1e17), so
    // only the long-double Hamiltonian, which final_fallback asks at margin factor 1, can give it.
    auto expect_long_double_tier = [](const RepairAre& are, const hinf::detail::NewtonFromStart& hamiltonian, const char* start_named) {
        Mat X;
        hinf::Check c;
        ASSERT_TRUE(hinf::detail::final_fallback(are.final_are(), 1.0, hamiltonian, X, c)) << c.message;
        const Mat reference = are.reference();
        EXPECT_LT((X - reference).norm(), 1e-10 * reference.norm());
        const control::CareRefinement long_double = are.newton_from(control::care_long_double(are.A, repair_p, are.Q, are.R, Mat(), 1.0));
        EXPECT_TRUE((X.array() == long_double.X.array()).all());
        // Refused as well at a repaired bar of 0: SB02OD fails at its margin, and the message
        // names both refused starts with their residuals.
        const hinf::detail::AcceptanceResidualsOverride refuse_repairs({.newton = 0.0, .repaired = 0.0});
        Mat none;
        EXPECT_FALSE(hinf::detail::final_fallback(are.final_are(), 1.0, hamiltonian, none, c));
        EXPECT_EQ(c.kind, "x_are");
        for (const char* named : {start_named, "Newton from the long-double Hamiltonian refused (start stabilizing", "SB02OD: "})
            EXPECT_NE(c.message.find(named), std::string::npos) << named << " in " << c.message;
    };
    {
        RepairAre are;
        are.A = two_wrong_side;
        are.sb02od_margin = 1e20;
        const Mat start = Mat::Zero(3, 3);
        ASSERT_EQ(hinf::detail::mirrored_start(are.A, repair_p, are.N, start).size(), 0);
        expect_long_double_tier(are, {start, are.newton_from(start), false}, "(start not stabilizing");
    }
    for (const Mat& A : {one_real_wrong_side, one_pair_wrong_side, two_wrong_side}) {
        RepairAre are;
        are.A = A;
        are.sb02od_margin = 1e20;
        const Mat start = 1.001 * are.reference();
        control::CareRefinement stalled = are.newton_from(start);
        ASSERT_TRUE(stalled.start_stabilizing);
        stalled.X = start;
        stalled.residual = 1e-6;
        expect_long_double_tier(are, {start, stalled, false}, "(start stabilizing, relative residual 1e-06)");
        // The same refused result under a bar it passes is kept as it is (the first tier).
        const hinf::detail::AcceptanceResidualsOverride lenient({.newton = 1e-12, .repaired = 1e-5});
        Mat kept;
        hinf::Check c;
        ASSERT_TRUE(hinf::detail::final_fallback(are.final_are(), 1.0, {start, stalled, false}, kept, c)) << c.message;
        EXPECT_TRUE((kept.array() == start.array()).all());
    }
}

// bracket_gamma_min on synthetic verdicts: true gamma_min 2 (coupling below it), so every
// failure above 2 is an artefact the check has to find (or, when monotone, leave alone).
namespace {
hinf::Check verdict_kind(const char* kind, double g) {
    hinf::Check c;
    c.kind = kind;
    c.message = std::string(kind) + " fails at " + std::to_string(g);
    return c;
}
hinf::LowerBounds bounds(double x_are, double y_are) {
    hinf::LowerBounds b;
    b.x_are = x_are;
    b.y_are = y_are;
    b.available = true;
    return b;
}
bool any_warning_contains(const std::vector<std::string>& warnings, const std::string& text) {
    return std::any_of(warnings.begin(), warnings.end(), [&](const std::string& w) { return w.find(text) != std::string::npos; });
}
}  // namespace

TEST(HinfBracket, SpuriousAreFailuresAboveGammaMinAreFoundAndNamed) {
    // The shape of the Sec. 6.1 beam at sensor noise 1e-5 before the care retries: the filter ARE
    // "fails" on a wide band above gamma_min (there SB02OD INFO = 5 at 4, 16, 64, 256), so the
    // upward search finds its first feasible gamma at 384 and the bisection alone ends near 300.
    const auto verdict = [](double g) {
        if (g <= 2.0) return verdict_kind("coupling", g);
        if (g >= 3.5 && g <= 300.0) return verdict_kind("y_are", g);
        return hinf::Check{};
    };
    const hinf::Parameters p;
    const hinf::Bracket b = hinf::bracket_gamma_min(verdict, bounds(1.5, 0.3), p);
    EXPECT_GT(b.hi, 2.0);
    EXPECT_LE(b.hi, 2.0 * (1.0 + p.gamma_tolerance));
    EXPECT_EQ(b.fail.kind, "coupling");
    EXPECT_TRUE(any_warning_contains(b.warnings, "non-monotone feasibility")) << ::testing::PrintToString(b.warnings);
    // Without the frequency-domain bounds nothing is re-examined: the old, wrong answer.
    const hinf::Bracket blind = hinf::bracket_gamma_min(verdict, hinf::LowerBounds{}, p);
    EXPECT_GT(blind.hi, 300.0);
    EXPECT_TRUE(blind.warnings.empty());
}

TEST(HinfBracket, GenuineAreFailureAboveItsBoundStandsWithoutWarning) {
    // X growing unbounded (not an imaginary-axis eigenvalue) can end feasibility above the
    // frequency-domain bound: every probe below fails too, so the verdict is kept.
    const auto verdict = [](double g) { return g <= 5.0 ? verdict_kind("y_are", g) : hinf::Check{}; };
    const hinf::Parameters p;
    const hinf::Bracket b = hinf::bracket_gamma_min(verdict, bounds(1.0, 0.5), p);
    EXPECT_GT(b.hi, 5.0);
    EXPECT_LE(b.hi, 5.0 * (1.0 + p.gamma_tolerance));
    EXPECT_EQ(b.fail.kind, "y_are");
    EXPECT_TRUE(b.warnings.empty()) << ::testing::PrintToString(b.warnings);
}

TEST(HinfBracket, TheBoundIsTheInfeasibleEndAndAContradictionIsNamed) {
    const hinf::Parameters p;
    // gamma_min equal to the full-information bound: two verdicts bracket it.
    const auto at_bound = [](double g) { return g <= 3.0 ? verdict_kind("x_are", g) : hinf::Check{}; };
    const hinf::Bracket b = hinf::bracket_gamma_min(at_bound, bounds(3.0, 1.0), p);
    EXPECT_EQ(b.lo, 3.0);
    EXPECT_LE(b.hi, 3.0 * (1.0 + 10.0 * p.gamma_tolerance));
    EXPECT_EQ(b.fail.kind, "x_are");
    EXPECT_NE(b.fail.message.find("full-information bound"), std::string::npos) << b.fail.message;
    // One verdict just above the bound and the check below it (8 before the first verdict moved
    // from L (1 + 10 gamma_tolerance) to L (1 + 1e-6): that bracket needed 4 bisection steps).
    EXPECT_EQ(b.steps, 2);
    EXPECT_LE(b.hi, 3.0 * (1.0 + 1e-6));
    // A feasible verdict below the bound: the bound is dropped, with a warning.
    const auto low = [](double g) { return g <= 1.0 ? verdict_kind("x_are", g) : hinf::Check{}; };
    const hinf::Bracket c = hinf::bracket_gamma_min(low, bounds(3.0, 1.0), p);
    EXPECT_LE(c.hi, 1.0 * (1.0 + p.gamma_tolerance));
    EXPECT_GT(c.hi, 1.0);
    EXPECT_TRUE(any_warning_contains(c.warnings, "below the frequency-domain lower bound")) << ::testing::PrintToString(c.warnings);
}

TEST(HinfBracket, UnexplainedFailuresEndTheUpwardSearchWithANamedError) {
    // The shape of the Sec. 6.1 beam with 90 modes at sensor noise 1e-5: the Y-ARE solver fails
    // (SB02OD INFO = 5, then the long-double Hamiltonian's residual) at every gamma from the
    // bound to ~1e4, each verdict seconds; the old search went on to gamma_max and then probed
    // below (300 s). Now four successive failures above the Y-ARE's own bound end it.
    int asked = 0;
    const auto verdict = [&](double g) {
        ++asked;
        return g < 1e4 ? verdict_kind("y_are", g) : hinf::Check{};
    };
    try {
        hinf::bracket_gamma_min(verdict, bounds(3.0, 0.27), hinf::Parameters{});
        FAIL() << "expected gamma_min_unresolved";
    } catch (const NumericalError& e) {
        EXPECT_EQ(e.condition(), "gamma_min_unresolved");
        const std::string m = e.what();
        EXPECT_NE(m.find("Y-ARE (4.24) failed at 4 successive gammas from 3.000003"), std::string::npos) << m;
        EXPECT_NE(m.find("bound 0.27"), std::string::npos) << m;
        EXPECT_NE(m.find("y_are fails at 48.0"), std::string::npos) << m;  // the last verdict's own message
    }
    EXPECT_EQ(asked, hinf::max_unexplained_failures);  // L (1 + 1e-6), L (1 + 1e-3), 4x, 16x
    // Failures the bound explains (below it, or the coupling condition) do not count.
    asked = 0;
    const auto coupling = [&](double g) {
        ++asked;
        return g < 1e3 ? verdict_kind("coupling", g) : hinf::Check{};
    };
    const hinf::Bracket b = hinf::bracket_gamma_min(coupling, bounds(3.0, 0.27), hinf::Parameters{});
    EXPECT_GE(b.hi, 1e3);
    EXPECT_EQ(b.fail.kind, "coupling");
}

TEST(HinfBracket, EveryLoopIsCapped) {
    // The whole bracket, probes included, stops at p.max_verdicts with a named error.
    const auto spurious = [](double g) {
        if (g <= 2.0) return verdict_kind("coupling", g);
        if (g >= 3.5 && g <= 300.0) return verdict_kind("y_are", g);
        return hinf::Check{};
    };
    hinf::Parameters p;
    p.max_verdicts = 10;
    int asked = 0;
    try {
        hinf::bracket_gamma_min([&](double g) { ++asked; return spurious(g); }, bounds(1.5, 0.3), p);
        FAIL() << "expected gamma_min_work_limit";
    } catch (const NumericalError& e) {
        EXPECT_EQ(e.condition(), "gamma_min_work_limit");
        EXPECT_NE(std::string(e.what()).find("after 10 Riccati solves"), std::string::npos) << e.what();
    }
    EXPECT_EQ(asked, 10);
    // A tolerance below the spacing of doubles: the bisection stops at adjacent doubles.
    p = hinf::Parameters{};
    p.gamma_tolerance = 1e-300;
    const auto coupling = [](double g) { return g <= 2.0 ? verdict_kind("coupling", g) : hinf::Check{}; };
    const hinf::Bracket b = hinf::bracket_gamma_min(coupling, hinf::LowerBounds{}, p);
    EXPECT_GT(b.hi, 2.0);
    EXPECT_LE(b.hi, 2.0 * (1.0 + 4 * std::numeric_limits<double>::epsilon()));
    EXPECT_LT(b.steps, 70);
}

TEST(HinfBadInput, RankDeficientWeightsAreNamed) {
    try {
        hinf::scale(plant_at(x0, false, 0.01, synthetic_weights(0.0, 1e-3)));
        FAIL() << "expected D12_rank_deficient";
    } catch (const NumericalError& e) {
        EXPECT_EQ(e.condition(), "D12_rank_deficient");
        EXPECT_NE(std::string(e.what()).find("control weight"), std::string::npos) << e.what();
    }
    try {
        hinf::scale(plant_at(x0, false, 0.01, synthetic_weights(0.4, 0.0)));
        FAIL() << "expected D21_rank_deficient";
    } catch (const NumericalError& e) {
        EXPECT_EQ(e.condition(), "D21_rank_deficient");
        EXPECT_NE(std::string(e.what()).find("sensor-noise weight"), std::string::npos) << e.what();
    }
}

TEST(HinfBadInput, NoFeasibleGammaNamesTheFailedCondition) {
    // gamma_max below gamma_min: the bisection has nothing feasible to find.
    for (hinf::Method method : {hinf::Method::diagonal, hinf::Method::exact}) {
        const GeneralizedPlant g = plant_at(x0, false);
        hinf::Parameters p;
        p.gamma_max = 1e-3;
        try {
            hinf::gamma_min(g, hinf::scale(g), method, p, false);
            FAIL() << "expected gamma_infeasible";
        } catch (const NumericalError& e) {
            EXPECT_EQ(e.condition(), "gamma_infeasible");
            const std::string m = e.what();
            EXPECT_TRUE(m.find("ARE") != std::string::npos || m.find("coupling") != std::string::npos) << m;
        }
    }
}

TEST(HinfBadInput, AreWithoutAdmissibleSolution) {
    // x' = x + w + 0 u: the unstable mode cannot be reached by u, so (A, B2) is not stabilizable
    // and the X-ARE (4.23) has no stabilizing solution X >= 0 at any gamma.
    GeneralizedPlant g = scalar_plant(-1.0, 1.0);
    g.B2.value(0, 0) = 0.0;
    g.block_diagonal = false;  // the exact method needs no diagonal Gramians (undefined for x' = x)
    try {
        hinf::gamma_min(g, hinf::scale(g), hinf::Method::exact, hinf::Parameters{}, false);
        FAIL() << "expected gamma_infeasible";
    } catch (const NumericalError& e) {
        EXPECT_EQ(e.condition(), "gamma_infeasible");
        const std::string m = e.what();
        // SB02OD finds the stabilizing solution of the indefinite X-ARE, but it is negative
        // definite: condition (i) X >= 0 of Sec. 4.1.2 is what fails.
        EXPECT_NE(m.find("X_inf >= 0 fails"), std::string::npos) << m;
    }
}
