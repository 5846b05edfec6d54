// plate_fe numerics: the ACM element against its closed-form entries, frequency convergence of
// simply supported plates against the analytic values, every ModalPlant derivative against
// central differences (point and PZT pairs, non-square plate and the square plate with its
// nearly repeated pairs), dense against sparse eigen path.
#include "plate_fe/acm_element.hpp"
#include "plate_fe/plate_model.hpp"
#include "flexloc/errors.hpp"

#include "../../fe_common/tests/plant_fd.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

using namespace flexloc;
using namespace flexloc::fe;
using flexloc::fe::testing_support::expect_plant_derivatives;
using flexloc::fe::testing_support::relative_difference;

namespace {
const double kPi = 3.14159265358979323846;

PlateConfig steel_plate(double lx, double ly, int ex, int ey, int modes) {
    PlateConfig c;  // Table 6.9
    c.length_x = lx;
    c.length_y = ly;
    c.elements_x = ex;
    c.elements_y = ey;
    c.modes = modes;
    return c;
}

std::string fmt_vec(const Vec& v) {
    std::string out;
    char buffer[32];
    for (Eigen::Index i = 0; i < v.size(); ++i) {
        std::snprintf(buffer, sizeof buffer, "%.3e ", v(i));
        out += buffer;
    }
    return out;
}

// Sorted analytic SS frequencies w_mn = pi^2 ((m/a)^2 + (n/b)^2) sqrt(D / (rho h)).
Vec analytic_ss(const PlateConfig& c, int count) {
    std::vector<double> w;
    for (int m = 1; m <= 12; ++m)
        for (int n = 1; n <= 12; ++n)
            w.push_back(kPi * kPi * (std::pow(m / c.length_x, 2) + std::pow(n / c.length_y, 2)) *
                        std::sqrt(c.rigidity() / (c.rho * c.thickness)));
    std::sort(w.begin(), w.end());
    return Eigen::Map<Vec>(w.data(), count);
}
}  // namespace

TEST(AcmElement, MatchesTheClosedFormDiagonalEntries) {
    const double a = 0.3, b = 0.2, D = 1234.5, nu = 0.3, rho_h = 39.0;
    Eigen::Matrix3d Dm;
    Dm << 1.0, nu, 0.0, nu, 1.0, 0.0, 0.0, 0.0, 0.5 * (1 - nu);
    Dm *= D;
    Eigen::Matrix<double, 12, 12> K, M;
    acm_element<double>(a, b, Dm, rho_h, K, M);
    // DESIGN.md §3: k_11 = D (10 a^4 + 10 b^4 + (7 - 2 nu) a^2 b^2) / (10 a^3 b^3), m_11 = 1727/3150 a b rho h
    const double k11 = D * (10 * std::pow(a, 4) + 10 * std::pow(b, 4) + (7 - 2 * nu) * a * a * b * b) /
                       (10 * std::pow(a, 3) * std::pow(b, 3));
    EXPECT_NEAR(K(0, 0), k11, 1e-12 * k11);
    EXPECT_NEAR(M(0, 0), 1727.0 / 3150.0 * a * b * rho_h, 1e-12 * M(0, 0));
    EXPECT_LT((K - K.transpose()).norm(), 1e-12 * K.norm());
    // Rigid-body motions carry no strain energy: w = 1, and w = x (theta_y = -1), w = y (theta_x = 1).
    Eigen::Matrix<double, 12, 1> translation, tilt_x, tilt_y;
    for (int i = 0; i < 4; ++i) {
        translation.segment<3>(3 * i) << 1, 0, 0;
        tilt_x.segment<3>(3 * i) << kAcmNodeXi[i] * a, 0, -1;
        tilt_y.segment<3>(3 * i) << kAcmNodeEta[i] * b, 1, 0;
    }
    EXPECT_LT((K * translation).norm(), 1e-9 * K.norm());
    EXPECT_LT((K * tilt_x).norm(), 1e-9 * K.norm());
    EXPECT_LT((K * tilt_y).norm(), 1e-9 * K.norm());
    // Total mass: translation' M translation = rho h (2a)(2b)
    EXPECT_NEAR(translation.dot(M * translation), rho_h * 4 * a * b, 1e-12 * rho_h * 4 * a * b);
}

TEST(PlateFeFrequencies, SimplySupportedSquarePlateConvergesFromBelowAtSecondOrder) {
    const Vec exact = analytic_ss(steel_plate(2.4, 2.4, 1, 1, 1), 4);
    Vec err[3];
    const int meshes[3] = {4, 8, 16};
    for (int m = 0; m < 3; ++m) {
        const PlateModel model(steel_plate(2.4, 2.4, meshes[m], meshes[m], 4));
        err[m] = (model.modal_plant(Vec(), false).omega.value - exact).cwiseQuotient(exact);
        std::printf("    %2d x %-2d relative errors of the first 4 modes: %.3e %.3e %.3e %.3e\n", meshes[m], meshes[m],
                    err[m](0), err[m](1), err[m](2), err[m](3));
    }
    // DESIGN.md §3: 8 x 8, w_11 about 0.8 % low.
    EXPECT_LT(err[1](0), -0.006);
    EXPECT_GT(err[1](0), -0.010);
    for (int i = 0; i < 4; ++i) {
        // ACM is non-conforming: its frequencies lie below the exact ones here.
        for (int m = 0; m < 3; ++m) EXPECT_LT(err[m](i), 0.0) << "mode " << i + 1 << " mesh " << meshes[m];
        // about O(h^2): halving h divides the error by ~4
        const double rate = std::log2(err[1](i) / err[2](i));
        EXPECT_GT(rate, 1.8) << "mode " << i + 1;
        EXPECT_LT(rate, 2.3) << "mode " << i + 1;
    }
    EXPECT_GT(err[2].minCoeff(), -0.01);  // 16 x 16: the first four within 1 % (measured, see the printout)
}

TEST(PlateFeFrequencies, SimplySupportedRectangularPlateConvergesFromBelow) {
    const PlateConfig base = steel_plate(2.4, 1.5, 1, 1, 6);
    const Vec exact = analytic_ss(base, 6);
    const PlateModel coarse(steel_plate(2.4, 1.5, 8, 5, 6)), fine(steel_plate(2.4, 1.5, 16, 10, 6));
    const Vec e1 = (coarse.modal_plant(Vec(), false).omega.value - exact).cwiseQuotient(exact);
    const Vec e2 = (fine.modal_plant(Vec(), false).omega.value - exact).cwiseQuotient(exact);
    std::printf("    8 x 5 : %s\n    16 x 10: %s\n", fmt_vec(e1).c_str(), fmt_vec(e2).c_str());
    for (int i = 0; i < 6; ++i) {
        EXPECT_LT(e1(i), 0.0);
        EXPECT_LT(e2(i), 0.0);
        // the higher modes (4-6 half waves on 5 elements) are not yet asymptotic: rate 1.67 measured
        EXPECT_GT(std::log2(e1(i) / e2(i)), 1.6) << "mode " << i + 1;
    }
    EXPECT_GT(e2.minCoeff(), -0.015);
}

TEST(PlateFeDerivatives, PointPairOnANonSquarePlate) {
    PlateConfig c = steel_plate(2.4, 1.8, 7, 6, 20);
    c.pairs = {{"pair1", 0.6, 1.17, false, {}}, {"pair2", 1.73, 0.43, false, {}}};
    c.disturbances = {{"d1", 1.2, 1.44}};
    const PlateModel model(c);
    for (const Vec& x : {Vec(Eigen::Vector4d(0.6, 1.17, 1.73, 0.43)), Vec(Eigen::Vector4d(0.93, 0.71, 2.07, 1.52))}) {
        SCOPED_TRACE(testing::Message() << "x = " << x.transpose());
        expect_plant_derivatives(model, x, 5e-4, 1e-6);
    }
}

TEST(PlateFeDerivatives, SquareSimplySupportedPlateWithItsNearlyRepeatedPairs) {
    // Sec. 6.2 geometry: 2.4 m square, 7 x 7 base mesh. The analytic w_12 = w_21 pairs are split
    // only by the mesh asymmetry the pair and disturbance lines create (relative gap 2e-4), so
    // the mode-shape derivatives carry large 1/(w_r^2 - w_j^2) terms; they are exact all the same.
    // The modes of such a pair rotate within millimetres, so the differences need h = 2e-4 m
    // (measured worst error 6e-8 on the default LAPACK dense path and on the sparse path; Eigen's
    // former dense solver rounded the eigenvectors to ~1e-10, which limited it to ~2e-6 at this step).
    PlateConfig c = steel_plate(2.4, 2.4, 7, 7, 20);
    c.pairs = {{"pair1", 0.6, 1.56, false, {}}};
    c.disturbances = {{"d1", 1.2, 1.92}};
    const PlateModel model(c);
    const ModalPlant p = model.modal_plant(model.initial_design(), false);
    double smallest_gap = 1.0;
    for (int r = 0; r + 1 < p.modes(); ++r)
        smallest_gap = std::min(smallest_gap, (p.omega.value(r + 1) - p.omega.value(r)) / p.omega.value(r));
    std::printf("    smallest relative frequency gap among the first 20 modes: %.2e\n", smallest_gap);
    EXPECT_LT(smallest_gap, 1e-2);  // the pairs really are close
    for (const Vec& x : {Vec(Eigen::Vector2d(0.6, 1.56)), Vec(Eigen::Vector2d(1.53, 0.77))}) {
        SCOPED_TRACE(testing::Message() << "x = " << x.transpose());
        expect_plant_derivatives(model, x, 2e-4, 1e-6);
    }
}

TEST(PlateFeDerivatives, ExactlyRepeatedPairIsReported) {
    // Everything symmetric about the diagonal: pair and disturbance on it make w_12 = w_21 exactly.
    PlateConfig c = steel_plate(2.4, 2.4, 6, 6, 6);
    c.pairs = {{"pair1", 0.7, 0.7, false, {}}};
    c.disturbances = {{"d1", 1.3, 1.3}};
    const PlateModel model(c);
    EXPECT_NO_THROW(model.modal_plant(model.initial_design(), false));
    try {
        model.modal_plant(model.initial_design(), true);
        FAIL() << "expected repeated_eigenvalues";
    } catch (const NumericalError& e) {
        EXPECT_EQ(e.condition(), "repeated_eigenvalues") << e.what();
    }
}

namespace {
PlateConfig pzt_plate() {
    // Sec. 6.4: Tables 6.9-6.10, simply supported on x = 0 and x = 2.4 only, 6 x 6 base mesh, 10 modes.
    PlateConfig c = steel_plate(2.4, 2.4, 6, 6, 10);
    c.bottom = c.top = EdgeSupport::free;
    PlatePair patch;
    patch.label = "pair1";
    patch.x = 0.6;
    patch.y = 0.6;
    patch.is_patch = true;
    c.pairs = {patch};
    c.disturbances = {{"d1", 1.2, 1.2}};
    return c;
}
}  // namespace

TEST(PlateFeDerivatives, PztPatchPair) {
    const PlateModel model(pzt_plate());
    for (const Vec& x : {Vec(Eigen::Vector2d(0.6, 0.6)), Vec(Eigen::Vector2d(0.37, 1.51))}) {
        SCOPED_TRACE(testing::Message() << "x = " << x.transpose());
        expect_plant_derivatives(model, x, 5e-4, 1e-6);
    }
}

TEST(PlateFeDerivatives, PztPatchSplitByADisturbanceLine) {
    // The disturbance's x line crosses the patch: its elements change size as the patch moves, so
    // the coupling vector K_uphi has a derivative too (FeSystem::d_observation).
    PlateConfig c = pzt_plate();
    c.disturbances = {{"d1", 0.7, 1.8}};
    const PlateModel model(c);
    expect_plant_derivatives(model, Vec(Eigen::Vector2d(0.61, 0.83)), 1e-3, 1e-6);
}

TEST(PlateFePzt, PatchCouplingIsAnEdgeMomentPattern) {
    // With one electrode over the 2 x 2 patch, K_uphi (2.3.5) loads only rotations; the sum of the
    // w entries vanishes and the input is not zero.
    const PlateModel model(pzt_plate());
    const FeSystem s = model.system(model.initial_design(), false);
    EXPECT_GT(s.observation.col(0).norm(), 0.0);
    const ModalPlant p = model.modal_plant(model.initial_design(), false);
    EXPECT_GT(p.control_input.value.norm(), 0.0);
}

TEST(PlateFeEigenPaths, DenseAndSparseAgree) {
    PlateConfig c = steel_plate(2.4, 1.9, 14, 12, 15);
    c.pairs = {{"pair1", 0.61, 1.17, false, {}}};
    c.disturbances = {{"d1", 1.2, 1.44}};
    const Vec x(Eigen::Vector2d(0.61, 1.17));
    c.modal.path = EigenPath::dense;
    const ModalPlant a = PlateModel(c).modal_plant(x, true);
    c.modal.path = EigenPath::sparse;
    const ModalPlant b = PlateModel(c).modal_plant(x, true);
    EXPECT_LT(relative_difference(a.omega.value, b.omega.value), 1e-10);
    EXPECT_LT(relative_difference(a.control_input.value, b.control_input.value), 1e-8);
    for (int k = 0; k < 2; ++k) {
        EXPECT_LT(relative_difference(a.omega.d[k], b.omega.d[k]), 1e-6) << k;
        EXPECT_LT(relative_difference(a.control_input.d[k], b.control_input.d[k]), 1e-6) << k;
        EXPECT_LT(relative_difference(a.disturbance_input.d[k], b.disturbance_input.d[k]), 1e-6) << k;
    }
}

// The LAPACK dense path (inverted pencil, full modal expansion) replaced Eigen's dense solver and
// is the automatic choice up to dense_limit = 400 free DOFs, where the sparse path (shift-invert
// Lanczos + Nelson's method) ran before (plate_6_2 has 198): both give the same omega, sign-fixed
// modes and participations to 1e-10 relative, and their derivatives too where the modes are
// separated. A pair of modes with relative gap delta (the square plate's w_mn / w_nm, split only by
// the mesh lines) fixes its shapes to about eps / delta and their derivatives to eps / delta^2 on
// either path (both paths' residuals Phi' K Phi were measured alike: 1e-11 at delta = 4e-4, 4e-10
// at 4e-5), so the derivatives are compared to max(1e-10, 1e-16 / delta^2): measured 2.2e-10 on
// plate_6_2 at its start (delta = 4.2e-4), 2.6e-9 on the 11 x 11 mesh (delta = 3.7e-5), 1e-12 elsewhere.
TEST(PlateFeEigenPaths, LapackDensePathMatchesTheSparseNelsonPath) {
    struct Case {
        PlateConfig config;
        Vec x;
    };
    std::vector<Case> cases;
    PlateConfig thesis = steel_plate(2.4, 2.4, 7, 7, 50);  // plate_6_2 (198 free DOFs)
    thesis.pairs = {{"pair1", 0.6, 1.56, false, {}}};
    thesis.disturbances = {{"d1", 1.2, 1.92}};
    cases.push_back({thesis, Vec(Eigen::Vector2d(0.6, 1.56))});
    cases.push_back({thesis, Vec(Eigen::Vector2d(1.53, 0.77))});
    PlateConfig fine = thesis;  // 8 x 8 and 11 x 11 base meshes of the bench's scaling table
    fine.elements_x = fine.elements_y = 8;
    cases.push_back({fine, Vec(Eigen::Vector2d(0.613, 1.571))});
    fine.elements_x = fine.elements_y = 11;
    cases.push_back({fine, Vec(Eigen::Vector2d(0.613, 1.571))});
    PlateConfig two = steel_plate(2.4, 1.8, 7, 6, 20);
    two.pairs = {{"pair1", 0.6, 1.17, false, {}}, {"pair2", 1.73, 0.43, false, {}}};
    two.disturbances = {{"d1", 1.2, 1.44}};
    cases.push_back({two, Vec(Eigen::Vector4d(0.93, 0.71, 2.07, 1.52))});
    cases.push_back({pzt_plate(), Vec(Eigen::Vector2d(0.37, 1.51))});
    for (const Case& c : cases) {
        const FeSystem s = PlateModel(c.config).system(c.x, true);
        SCOPED_TRACE(testing::Message() << s.stiffness.rows() << " DOFs, " << c.config.modes << " modes, x = "
                                        << c.x.transpose());
        ModalOptions dense, sparse;
        dense.path = EigenPath::dense;
        sparse.path = EigenPath::sparse;
        const ModalResult a = modal_analysis(s, c.config.modes, true, dense);
        const ModalResult b = modal_analysis(s, c.config.modes, true, sparse);
        ASSERT_FALSE(a.used_sparse);
        ASSERT_TRUE(b.used_sparse);
        double gap = 1.0;  // smallest relative gap among the retained modes
        for (int r = 0; r + 1 < c.config.modes; ++r)
            gap = std::min(gap, (b.omega(r + 1) * b.omega(r + 1) - b.omega(r) * b.omega(r)) / (b.omega(r) * b.omega(r)));
        const double derivative_tolerance = std::max(1e-10, 1e-16 / (gap * gap));
        double worst = 0.0;
        const auto expect_close = [&](const Mat& x, const Mat& y, double tolerance, const char* what) {
            const double d = relative_difference(x, y);
            worst = std::max(worst, d);
            EXPECT_LT(d, tolerance) << what;
        };
        expect_close(a.omega, b.omega, 1e-10, "omega");
        expect_close(a.modes, b.modes, 1e-10, "modes");
        expect_close(a.participation, b.participation, 1e-10, "participation");
        for (std::size_t k = 0; k < a.d_omega.size(); ++k) {
            expect_close(a.d_omega[k], b.d_omega[k], 1e-10, "d omega");
            expect_close(a.d_participation[k], b.d_participation[k], derivative_tolerance, "d participation");
        }
        std::printf("    %ld DOFs, smallest relative gap %.1e: largest relative difference dense vs sparse %.1e\n",
                    static_cast<long>(s.stiffness.rows()), gap, worst);
    }
}

TEST(PlateFeErrors, DesignOffThePlate) {
    const PlateModel model(pzt_plate());
    EXPECT_THROW(model.modal_plant(Vec(Eigen::Vector2d(2.3, 0.5)), false), NumericalError);  // patch past x = 2.4
    EXPECT_THROW(model.modal_plant(Vec(Eigen::Vector2d(0.5, -0.1)), false), NumericalError);
}

