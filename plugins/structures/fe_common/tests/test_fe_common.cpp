// Tests of the shared FE machinery: the remesher's node derivatives and the exact modal
// sensitivities of a parametric symmetric pencil, dense and sparse paths.
#include "fe_common/mesh1d.hpp"
#include "fe_common/modal_analysis.hpp"
#include "flexloc/errors.hpp"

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

TEST(ModalAnalysis, RepeatedEigenvaluesAreRefusedForDerivatives) {
    // Two identical, uncoupled oscillators: a repeated eigenvalue.
    FeSystem s;
    s.stiffness = Mat(Eigen::Vector3d(2.0, 2.0, 5.0).asDiagonal()).sparseView();
    s.mass = Mat(Mat::Identity(3, 3)).sparseView();
    s.d_stiffness = {s.mass};
    s.d_mass = {SparseMatrix(3, 3)};
    s.observation = Mat::Ones(3, 1);
    EXPECT_NO_THROW(modal_analysis(s, 3, false));
    try {
        modal_analysis(s, 3, true);
        FAIL() << "expected a NumericalError";
    } catch (const NumericalError& e) {
        EXPECT_EQ(e.condition(), "repeated_eigenvalues");
        EXPECT_NE(std::string(e.what()).find("modes 1 and 2"), std::string::npos) << e.what();
    }
}

TEST(ModalAnalysis, MoreModesThanDofsIsAnError) {
    const FeSystem s = chain(0.0, 5, false);
    EXPECT_THROW(modal_analysis(s, 6, false), NumericalError);
}
