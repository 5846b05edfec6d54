// Tests of the shared FE machinery: the remesher's node derivatives and the exact modal
// sensitivities of a parametric symmetric pencil, dense and sparse paths.
#include "fe_common/mesh1d.hpp"
#include "fe_common/modal_analysis.hpp"
#include "flexloc/errors.hpp"

#include <Eigen/Geometry>
#include <Eigen/QR>
#include <gtest/gtest.h>

#include <cmath>

using namespace flexloc;
using namespace flexloc::fe;

TEST(Mesh1D, PinsGetNodesAndSpansAreUniformUnderTheMaximumLength) {
    const std::vector<Pin> pins = {{0.25, 0, "pair1"}, {0.35, -1, "d1"}};
    const Mesh1D mesh = build_mesh_1d(1.0, 0.1, pins, 1, 1e-9);
    ASSERT_EQ(mesh.pin_node.size(), 2u);
    EXPECT_DOUBLE_EQ(mesh.nodes(mesh.pin_node[0]), 0.25);
    EXPECT_DOUBLE_EQ(mesh.nodes(mesh.pin_node[1]), 0.35);
    // spans 0.25 -> 3 elements, 0.1 -> 1, 0.65 -> 7
    EXPECT_EQ(mesh.elements(), 11);
    for (int e = 0; e < mesh.elements(); ++e) EXPECT_LE(mesh.element_length(e), 0.101);
    // moving the pair stretches [0, 0.25] and compresses [0.25, 0.35]; the rest is fixed
    double total = 0.0;
    for (int e = 0; e < mesh.elements(); ++e) total += mesh.element_length_derivative(e, 0);
    EXPECT_NEAR(total, 0.0, 1e-14);
    EXPECT_NEAR(mesh.element_length_derivative(0, 0), 1.0 / 3.0, 1e-14);
    EXPECT_NEAR(mesh.element_length_derivative(3, 0), -1.0, 1e-14);
    EXPECT_NEAR(mesh.element_length_derivative(4, 0), 0.0, 1e-14);
    EXPECT_TRUE(mesh.conflicts.empty());
}

TEST(Mesh1D, CoincidingPinsThatMoveDifferentlyAreReported) {
    const Mesh1D mesh = build_mesh_1d(1.0, 0.2, {{0.5, 0, "pair1"}, {0.5, -1, "d1"}}, 1, 1e-9);
    EXPECT_EQ(mesh.pin_node[0], mesh.pin_node[1]);
    ASSERT_EQ(mesh.conflicts.size(), 1u);
}

TEST(Mesh1D, NearlyCoincidingPinsThatMoveDifferentlyAreDegenerate) {
    // 2.4e-7 apart (as a patch line and the disturbance of plate_2pzt_6_5 at x4 = 1.0799997):
    // not merged, so the element between them would be degenerate; 1e-3 h_max apart is still fine.
    const Mesh1D close = build_mesh_1d(1.0, 0.2, {{0.5 - 2.4e-7, 0, "pair1"}, {0.5, -1, "d1"}}, 1, 1e-9);
    ASSERT_EQ(close.degenerate.size(), 1u);
    EXPECT_NE(close.degenerate.front().find("pair1 and d1"), std::string::npos) << close.degenerate.front();
    const Mesh1D apart = build_mesh_1d(1.0, 0.2, {{0.5 - 1.01 * kMinElementFraction * 0.2, 0, "pair1"}, {0.5, -1, "d1"}}, 1, 1e-9);
    EXPECT_TRUE(apart.degenerate.empty());
    // Pins that move together (a patch's own lines) are never degenerate, nor merged ones.
    const Mesh1D together = build_mesh_1d(1.0, 0.2, {{0.5 - 1e-7, 0, "pair1"}, {0.5, 0, "pair1"}}, 1, 1e-9);
    EXPECT_TRUE(together.degenerate.empty());
    const Mesh1D merged = build_mesh_1d(1.0, 0.2, {{0.5 - 1e-10, 0, "pair1"}, {0.5, -1, "d1"}}, 1, 1e-9);
    EXPECT_TRUE(merged.degenerate.empty());
}

namespace {
// A parametric chain: springs k_i(p), masses m_i(p); K, M tridiagonal/diagonal, derivatives exact.
FeSystem chain(double p, int n, bool with_derivative) {
    std::vector<Eigen::Triplet<double>> k, m, dk, dm;
    for (int i = 0; i < n; ++i) {
        const double ki = 1.0 + 0.3 * i + p * (i % 3), dki = (i % 3);
        const double mi = 1.0 + 0.1 * std::sin(i) + 0.2 * p * (i % 2), dmi = 0.2 * (i % 2);
        // spring between i-1 and i (ground for i = 0)
        k.emplace_back(i, i, ki);
        dk.emplace_back(i, i, dki);
        if (i > 0) {
            k.emplace_back(i - 1, i - 1, ki);
            k.emplace_back(i - 1, i, -ki);
            k.emplace_back(i, i - 1, -ki);
            dk.emplace_back(i - 1, i - 1, dki);
            dk.emplace_back(i - 1, i, -dki);
            dk.emplace_back(i, i - 1, -dki);
        }
        m.emplace_back(i, i, mi);
        dm.emplace_back(i, i, dmi);
    }
    FeSystem s;
    s.stiffness.resize(n, n);
    s.stiffness.setFromTriplets(k.begin(), k.end());
    s.mass.resize(n, n);
    s.mass.setFromTriplets(m.begin(), m.end());
    if (with_derivative) {
        SparseMatrix a(n, n), b(n, n);
        a.setFromTriplets(dk.begin(), dk.end());
        b.setFromTriplets(dm.begin(), dm.end());
        s.d_stiffness = {a};
        s.d_mass = {b};
    }
    s.observation = Mat::Zero(n, 2);
    s.observation(n / 3, 0) = 1.0;
    s.observation(n / 2, 1) = 1.0;
    s.observation(n - 1, 1) = 0.5;
    return s;
}

void check_against_central_differences(EigenPath path) {
    const int n = 60, N = 8;
    const double p = 0.37, h = 1e-5;
    ModalOptions opt;
    opt.path = path;
    const ModalResult r = modal_analysis(chain(p, n, true), N, true, opt);
    EXPECT_EQ(r.used_sparse, path == EigenPath::sparse);
    const ModalResult up = modal_analysis(chain(p + h, n, false), N, false, opt);
    const ModalResult down = modal_analysis(chain(p - h, n, false), N, false, opt);
    const Vec fd_omega = (up.omega - down.omega) / (2 * h);
    const Mat fd_part = (up.participation - down.participation) / (2 * h);
    EXPECT_LT((fd_omega - r.d_omega[0]).norm(), 1e-7 * r.d_omega[0].norm());
    EXPECT_LT((fd_part - r.d_participation[0]).norm(), 1e-6 * r.d_participation[0].norm());
    // mass normalization
    const Mat mm = r.modes.transpose() * (chain(p, n, false).mass * r.modes);
    EXPECT_LT((mm - Mat::Identity(N, N)).norm(), 1e-10);
}
}  // namespace

TEST(ModalAnalysis, DenseDerivativesMatchCentralDifferences) { check_against_central_differences(EigenPath::dense); }
TEST(ModalAnalysis, SparseNelsonDerivativesMatchCentralDifferences) {
    check_against_central_differences(EigenPath::sparse);
}

TEST(ModalAnalysis, DenseAndSparsePathsAgree) {
    const FeSystem s = chain(0.2, 80, true);
    ModalOptions dense, sparse;
    dense.path = EigenPath::dense;
    sparse.path = EigenPath::sparse;
    const ModalResult a = modal_analysis(s, 10, true, dense), b = modal_analysis(s, 10, true, sparse);
    EXPECT_LT((a.omega - b.omega).norm(), 1e-10 * a.omega.norm());
    EXPECT_LT((a.participation - b.participation).norm(), 1e-8 * a.participation.norm());
    EXPECT_LT((a.d_participation[0] - b.d_participation[0]).norm(), 1e-7 * a.d_participation[0].norm());
}

TEST(ModalAnalysis, SingularStiffnessIsShiftedAndItsZeroFrequencyRefusedOnBothPaths) {
    // Without its ground spring the chain is free: K is singular (w_1 = 0, a rigid translation). Both
    // paths then factorize K - sigma M with sigma < 0, find the zero frequency and refuse it by name
    // (the first modal form divides by omega); the plate with E = 1e-300 (no stiffness outside its
    // patches) ends the same way (e2e Reliability.ExtremeValuesNameTheirCondition).
    FeSystem s = chain(0.2, 40, false);
    s.stiffness.coeffRef(0, 0) -= 1.0;  // k_0 = 1 + 0.3 * 0 + 0.2 * 0 is the ground spring
    for (EigenPath path : {EigenPath::dense, EigenPath::sparse}) {
        ModalOptions options;
        options.path = path;
        try {
            modal_analysis(s, 6, false, options);
            FAIL() << "expected zero_frequency";
        } catch (const NumericalError& e) {
            EXPECT_EQ(e.condition(), "zero_frequency") << e.what();
            EXPECT_NE(std::string(e.what()).find("1 of the first 6 modes"), std::string::npos) << e.what();
        }
    }
}

namespace {
// A pencil with a double eigenvalue at p = 0: K(p) = U diag(1, 2, 2, ...) U' + p K1, M(p) = I + p M1
// (U, K1, M1 fixed, deterministic). With two design variables the second direction either is twice
// the first (its G_2 = 2 G_1 commutes) or splits the degenerate plane in a basis rotated by 30 degrees.
FeSystem degenerate_pencil(double p, int n, bool with_derivatives, bool second_commutes = true, int design = 1) {
    Mat A(n, n), K1(n, n), M1(n, n);
    for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
            A(i, j) = std::sin(1.3 * i + 0.7 * j * j + 0.1);
            K1(i, j) = std::cos(0.37 * i * j + i + j);
            M1(i, j) = 0.05 * std::sin(0.21 * i * j + 0.5 * (i + j));
        }
    const Mat U = Eigen::HouseholderQR<Mat>(A).householderQ();
    Vec d(n);
    for (int i = 0; i < n; ++i) d(i) = i == 0 ? 1.0 : (i < 3 ? 2.0 : 1.0 + 1.2 * (i - 1) + 0.05 * i * i);
    const Mat K0 = U * d.asDiagonal() * U.transpose();
    Mat K2 = 2.0 * K1, M2 = 2.0 * M1;
    if (!second_commutes) {
        const Mat u = U.middleCols(1, 2);
        const Eigen::Matrix2d G1 = u.transpose() * K1 * u - 2.0 * u.transpose() * M1 * u;
        const Eigen::Matrix2d R = Eigen::Rotation2Dd(0.5235987756).toRotationMatrix();
        K2 = K1 + u * (R * G1 * R.transpose() - G1) * u.transpose();  // G_2 = R G_1 R'
        M2 = M1;
    }
    FeSystem s;
    s.stiffness = Mat(K0 + p * K1).sparseView();
    s.mass = Mat(Mat::Identity(n, n) + p * M1).sparseView();
    if (with_derivatives) {
        s.d_stiffness = {Mat(K1).sparseView()};
        s.d_mass = {Mat(M1).sparseView()};
        if (design == 2) {
            s.d_stiffness.push_back(Mat(K2).sparseView());
            s.d_mass.push_back(Mat(M2).sparseView());
        }
    }
    s.observation = Mat::Zero(n, 2);
    for (int i = 0; i < n; ++i) {
        s.observation(i, 0) = std::cos(0.7 * i);
        s.observation(i, 1) = 1.0 / (1.0 + i);
    }
    s.sign_reference = Vec::LinSpaced(n, 1.0, 2.0);
    return s;
}

// A rotation-invariant function of the modal data: R = P' diag(1 / (lambda_i + 1)) P over the first N
// modes (a resolvent-like sum, smooth in p while the cluster stays inside the first N modes).
Mat invariant(const Vec& omega, const Mat& P) {
    return P.transpose() * (omega.array().square() + 1.0).inverse().matrix().asDiagonal() * P;
}
Mat invariant_derivative(const ModalResult& r, int k) {
    const Vec D = (r.omega.array().square() + 1.0).inverse();
    const Vec dD = -(2.0 * r.omega.array() * r.d_omega[k].array()) * D.array().square();
    const Mat& P = r.participation;
    const Mat& dP = r.d_participation[k];
    return dP.transpose() * D.asDiagonal() * P + P.transpose() * D.asDiagonal() * dP + P.transpose() * dD.asDiagonal() * P;
}
}  // namespace

TEST(ModalAnalysis, RepeatedEigenvaluesAreRefusedByDefault) {
    const FeSystem s = degenerate_pencil(0.0, 30, true);
    EXPECT_NO_THROW(modal_analysis(s, 6, false));
    try {
        modal_analysis(s, 6, true);
        FAIL() << "expected a NumericalError";
    } catch (const NumericalError& e) {
        EXPECT_EQ(e.condition(), "repeated_eigenvalues");
        for (const char* part : {"modes 2 and 3", "relative gap", "degenerate_pair", "kink"})
            EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << part << " in " << e.what();
    }
}

TEST(ModalAnalysis, RepeatedPairStraddlingTheLastModeIsRefused) {
    ModalOptions opt;
    opt.repeated = RepeatedModes::degenerate_pair;
    for (EigenPath path : {EigenPath::dense, EigenPath::sparse}) {
        opt.path = path;
        try {
            modal_analysis(degenerate_pencil(0.0, 30, true), 2, true, opt);
            FAIL() << "expected a NumericalError";
        } catch (const NumericalError& e) {
            EXPECT_NE(std::string(e.what()).find("keep 1 or 3 modes"), std::string::npos) << e.what();
        }
    }
}

class DegeneratePair : public ::testing::TestWithParam<EigenPath> {};

TEST_P(DegeneratePair, ExactForRotationInvariantQuantities) {
    ModalOptions opt;
    opt.path = GetParam();
    opt.repeated = RepeatedModes::degenerate_pair;
    const int n = 30, N = 6;
    const ModalResult r = modal_analysis(degenerate_pencil(0.0, n, true), N, true, opt);
    EXPECT_EQ(r.used_sparse, GetParam() == EigenPath::sparse);
    ASSERT_EQ(r.degenerate_clusters.size(), 1u);
    EXPECT_NE(r.degenerate_clusters[0].find("modes 2 and 3"), std::string::npos) << r.degenerate_clusters[0];
    // Away from p = 0 the eigenvalues are distinct: central differences of the invariant are fine.
    const double h = 1e-5;
    const ModalResult up = modal_analysis(degenerate_pencil(h, n, false), N, false, opt);
    const ModalResult down = modal_analysis(degenerate_pencil(-h, n, false), N, false, opt);
    const Mat fd = (invariant(up.omega, up.participation) - invariant(down.omega, down.participation)) / (2 * h);
    const Mat analytic = invariant_derivative(r, 0);
    EXPECT_LT((fd - analytic).norm(), 1e-7 * analytic.norm()) << "fd\n" << fd << "\nanalytic\n" << analytic;
    // The split frequencies: the branch derivatives are the one-sided slopes of the sorted
    // frequencies (the branches cross at p = 0); forward differences carry O(h) error.
    const double hf = 1e-7;
    const ModalResult ahead = modal_analysis(degenerate_pencil(hf, n, false), N, false, opt);
    const Vec forward = (ahead.omega - r.omega) / hf;
    EXPECT_LT((forward - r.d_omega[0]).norm(), 1e-5 * r.d_omega[0].norm()) << forward.transpose() << "\n"
                                                                              << r.d_omega[0].transpose();
    // M-orthonormal after the rotation
    const Mat mm = r.modes.transpose() * (degenerate_pencil(0.0, n, false).mass * r.modes);
    EXPECT_LT((mm - Mat::Identity(N, N)).norm(), 1e-10);
}

TEST_P(DegeneratePair, CommutingDirectionsShareOneBasis) {
    ModalOptions opt;
    opt.path = GetParam();
    opt.repeated = RepeatedModes::degenerate_pair;
    const ModalResult r = modal_analysis(degenerate_pencil(0.0, 30, true, true, 2), 6, true, opt);
    ASSERT_EQ(r.d_omega.size(), 2u);
    EXPECT_LT((r.d_participation[1] - 2.0 * r.d_participation[0]).norm(), 1e-8 * r.d_participation[0].norm());
}

TEST_P(DegeneratePair, NonCommutingDirectionsAreRefused) {
    ModalOptions opt;
    opt.path = GetParam();
    opt.repeated = RepeatedModes::degenerate_pair;
    try {
        modal_analysis(degenerate_pencil(0.0, 30, true, false, 2), 6, true, opt);
        FAIL() << "expected a NumericalError";
    } catch (const NumericalError& e) {
        EXPECT_EQ(e.condition(), "repeated_eigenvalues");
        EXPECT_NE(std::string(e.what()).find("different bases"), std::string::npos) << e.what();
    }
}

INSTANTIATE_TEST_SUITE_P(Paths, DegeneratePair, ::testing::Values(EigenPath::dense, EigenPath::sparse));

TEST(ModalAnalysis, MoreModesThanDofsIsAnError) {
    const FeSystem s = chain(0.0, 5, false);
    EXPECT_THROW(modal_analysis(s, 6, false), NumericalError);
}
