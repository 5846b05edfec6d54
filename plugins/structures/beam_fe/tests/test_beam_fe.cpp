// beam_fe numerics: frequency convergence against the analytic Euler-Bernoulli values, mode
// shapes against the analytic SS modes, and every ModalPlant derivative against central
// finite differences (point and PZT pairs), dense against sparse eigen path.
#include "beam_fe/beam_model.hpp"
#include "flexloc/errors.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

using namespace flexloc;
using namespace flexloc::fe;

namespace {
BeamConfig unit_beam(int elements, EndSupport left, EndSupport right, int modes) {
    BeamConfig c;
    c.length = 1.0;
    c.EI = 1.0;
    c.rhoA = 1.0;
    c.elements = elements;
    c.modes = modes;
    c.left = left;
    c.right = right;
    return c;
}

// beta_i L of the first four modes; omega = (beta L)^2 sqrt(EI / (rhoA L^4)).
const double kPi = 3.14159265358979323846;
const double kClampedClamped[4] = {4.730040744862704, 7.853204624095838, 10.99560783800167, 14.13716549125746};
const double kCantilever[4] = {1.875104068711961, 4.694091132974175, 7.854757438237613, 10.99554073487547};

Vec analytic(EndSupport left, EndSupport right) {
    Vec w(4);
    for (int i = 0; i < 4; ++i) {
        double bl = (i + 1) * kPi;
        if (left == EndSupport::clamped && right == EndSupport::clamped) bl = kClampedClamped[i];
        if (left == EndSupport::clamped && right == EndSupport::free) bl = kCantilever[i];
        w(i) = bl * bl;
    }
    return w;
}

Vec relative_errors(int elements, EndSupport left, EndSupport right) {
    const BeamModel model(unit_beam(elements, left, right, 4));
    const ModalPlant plant = model.modal_plant(Vec(), false);
    const Vec exact = analytic(left, right);
    return (plant.omega.value - exact).cwiseQuotient(exact);
}

void expect_h4_convergence_from_above(EndSupport left, EndSupport right, double tolerance_at_16) {
    const Vec e4 = relative_errors(4, left, right), e8 = relative_errors(8, left, right),
              e16 = relative_errors(16, left, right);
    for (int i = 0; i < 4; ++i) {
        // Hermite elements are conforming: the Rayleigh quotient bounds the frequencies from above.
        EXPECT_GT(e8(i), 0.0) << "mode " << i + 1;
        EXPECT_GT(e16(i), 0.0) << "mode " << i + 1;
        EXPECT_LT(e16(i), tolerance_at_16) << "mode " << i + 1;
        // O(h^4): halving h divides the error by ~16 (measured 15.0-16.0 from 8 to 16 elements).
        // Finer meshes reach the dense solver's rounding floor (~1e-8 relative at 64 elements).
        const double rate = std::log2(e8(i) / e16(i));
        EXPECT_GT(rate, 3.8) << "mode " << i + 1;
        EXPECT_LT(rate, 4.2) << "mode " << i + 1;
        EXPECT_GT(e4(i), e8(i)) << "mode " << i + 1;
    }
}
}  // namespace

TEST(BeamFeFrequencies, SimplySupportedConvergesFromAboveAtFourthOrder) {
    expect_h4_convergence_from_above(EndSupport::simply_supported, EndSupport::simply_supported, 3e-4);
    // 10 elements (the beam_6_1_fem case): the first mode within 1e-5, mode 4 within 2e-3
    const Vec e10 = relative_errors(10, EndSupport::simply_supported, EndSupport::simply_supported);
    EXPECT_LT(e10(0), 1e-5);
    EXPECT_LT(e10(3), 2e-3);
}

TEST(BeamFeFrequencies, ClampedClampedConvergesFromAboveAtFourthOrder) {
    expect_h4_convergence_from_above(EndSupport::clamped, EndSupport::clamped, 5e-4);
}

TEST(BeamFeFrequencies, CantileverConvergesFromAboveAtFourthOrder) {
    expect_h4_convergence_from_above(EndSupport::clamped, EndSupport::free, 2e-4);
}

TEST(BeamFeModes, MassNormalizedShapesMatchTheAnalyticSimplySupportedModes) {
    // phi_i(x) = sqrt(2/L) sin(i pi x / L) (6.3); the FE participation of a point pair is phi_i(x_a).
    BeamConfig c = unit_beam(40, EndSupport::simply_supported, EndSupport::simply_supported, 5);
    c.pairs = {{"pair1", 0.25, false, {}}, {"pair2", 0.65, false, {}}};
    c.disturbances = {{"d1", 0.35}};
    const BeamModel model(c);
    const ModalPlant p = model.modal_plant(model.initial_design(), false);
    const double xs[3] = {0.25, 0.65, 0.35};
    for (int i = 0; i < 5; ++i) {
        for (int j = 0; j < 3; ++j) {
            const double fe = j < 2 ? p.control_input.value(i, j) : p.disturbance_input.value(i, 0);
            const double exact = std::sqrt(2.0) * std::sin((i + 1) * kPi * xs[j]);
            EXPECT_NEAR(std::abs(fe), std::abs(exact), 1e-4) << "mode " << i + 1 << " point " << xs[j];
        }
        // error outputs: w(pair1), w(pair2), w(d1); sensors collocated
        EXPECT_DOUBLE_EQ(p.error_output.value(0, i), p.control_input.value(i, 0));
        EXPECT_DOUBLE_EQ(p.error_output.value(2, i), p.disturbance_input.value(i, 0));
        EXPECT_DOUBLE_EQ(p.sensor_output.value(1, i), p.control_input.value(i, 1));
    }
}

#include "../../fe_common/tests/plant_fd.hpp"
using flexloc::fe::testing_support::expect_plant_derivatives;
using flexloc::fe::testing_support::relative_difference;

TEST(BeamFeDerivatives, PointPairsMatchCentralDifferencesAtSeveralPoints) {
    BeamConfig c = unit_beam(10, EndSupport::simply_supported, EndSupport::simply_supported, 10);
    c.pairs = {{"pair1", 0.25, false, {}}, {"pair2", 0.65, false, {}}};
    c.disturbances = {{"d1", 0.35}};
    const BeamModel model(c);
    for (const Vec& x : {Vec(Eigen::Vector2d(0.2713, 0.6621)), Vec(Eigen::Vector2d(0.123, 0.871)),
                         Vec(Eigen::Vector2d(0.47, 0.53))}) {
        SCOPED_TRACE(testing::Message() << "x = " << x.transpose());
        expect_plant_derivatives(model, x, 5e-4, 1e-6);
    }
}

TEST(BeamFeDerivatives, CantileverAndClampedEndsMatchCentralDifferences) {
    BeamConfig c = unit_beam(12, EndSupport::clamped, EndSupport::free, 8);
    c.pairs = {{"pair1", 0.61, false, {}}};
    c.disturbances = {{"d1", 0.35}, {"d2", 0.9}};
    expect_plant_derivatives(BeamModel(c), Vec::Constant(1, 0.61), 5e-4, 1e-6);
}

namespace {
BeamConfig pzt_beam() {
    // Sec. 6.3: aluminium-like beam 1 m x 10 mm x 5 mm, 0.1 m PZT patches.
    BeamConfig c;
    c.length = 1.0;
    c.thickness = 0.010;
    c.width = 0.005;
    c.EI = 7e10 * c.width * std::pow(c.thickness, 3) / 12.0;
    c.rhoA = 7850.0 * c.width * c.thickness;
    c.elements = 10;
    c.modes = 10;
    BeamPair p1{"pair1", 0.13, true, {}}, p2{"pair2", 0.61, true, {}};
    c.pairs = {p1, p2};
    c.disturbances = {{"d1", 0.35}};
    return c;
}
}  // namespace

TEST(BeamFeDerivatives, PztPatchPairsMatchCentralDifferences) {
    const BeamModel model(pzt_beam());
    for (const Vec& x : {Vec(Eigen::Vector2d(0.13, 0.61)), Vec(Eigen::Vector2d(0.41, 0.73))}) {
        SCOPED_TRACE(testing::Message() << "x = " << x.transpose());
        expect_plant_derivatives(model, x, 5e-4, 1e-6);
    }
}

TEST(BeamFePzt, PatchesAddMassStiffnessAndCoupling) {
    BeamConfig bare = pzt_beam();
    bare.pairs.clear();
    const Vec w_bare = BeamModel(bare).modal_plant(Vec(), false).omega.value;
    const BeamModel model(pzt_beam());
    const ModalPlant p = model.modal_plant(model.initial_design(), false);
    EXPECT_GT((p.omega.value - w_bare).norm(), 1e-3 * w_bare.norm());  // the patches change the beam
    // L_u = -K_uphi: equal and opposite end moments e31 b z; with z = (h + h_p)/2 = 6 mm
    EXPECT_GT(p.control_input.value.norm(), 0.0);
}

TEST(BeamFeEigenPaths, DenseAndSparseAgree) {
    // 60 elements, a PZT patch (so that d omega is physical, not mesh noise) and a point pair.
    BeamConfig c = pzt_beam();
    c.elements = 60;
    c.right = EndSupport::clamped;
    c.pairs[1] = {"pair2", 0.6031, false, {}};
    const Vec x(Eigen::Vector2d(0.1317, 0.6031));
    c.modal.path = EigenPath::dense;
    const ModalPlant a = BeamModel(c).modal_plant(x, true);
    c.modal.path = EigenPath::sparse;
    const ModalPlant b = BeamModel(c).modal_plant(x, true);
    EXPECT_LT(relative_difference(a.omega.value, b.omega.value), 1e-10);
    EXPECT_LT(relative_difference(a.control_input.value, b.control_input.value), 1e-8);
    EXPECT_LT(relative_difference(a.disturbance_input.value, b.disturbance_input.value), 1e-8);
    for (int k = 0; k < 2; ++k) {
        EXPECT_LT(relative_difference(a.omega.d[k], b.omega.d[k]), 1e-6) << k;
        EXPECT_LT(relative_difference(a.control_input.d[k], b.control_input.d[k]), 1e-6) << k;
        EXPECT_LT(relative_difference(a.error_output.d[k], b.error_output.d[k]), 1e-6) << k;
    }
}

TEST(BeamFeErrors, DesignOffTheBeamIsANumericalError) {
    BeamConfig c = unit_beam(10, EndSupport::simply_supported, EndSupport::simply_supported, 5);
    c.pairs = {{"pair1", 0.25, false, {}}};
    const BeamModel model(c);
    EXPECT_THROW(model.modal_plant(Vec::Constant(1, 1.2), false), NumericalError);
    EXPECT_THROW(model.modal_plant(Vec::Constant(1, -0.1), false), NumericalError);
}

TEST(BeamFeEmbeddedPairs, PairsNextToADisturbanceAndEachOtherKeepExactDerivatives) {
    // Sec. 6.1's optimum has both pairs next to the disturbance at 0.35: closer than 0.1 h_max
    // to another node, a pair rides inside an element (consistent load vector), no tiny element.
    BeamConfig c = unit_beam(10, EndSupport::simply_supported, EndSupport::simply_supported, 10);
    c.pairs = {{"pair1", 0.3531, false, {}}, {"pair2", 0.3462, false, {}}};
    c.disturbances = {{"d1", 0.35}};
    const BeamModel model(c);
    expect_plant_derivatives(model, Vec(Eigen::Vector2d(0.3531, 0.3462)), 2e-4, 1e-6);
    // exactly on the disturbance: values and derivatives are defined
    EXPECT_NO_THROW(model.modal_plant(Vec(Eigen::Vector2d(0.35, 0.35)), true));
}

TEST(BeamFeEmbeddedPairs, SwitchingFromANodeToAnEmbeddedLoadChangesThePlantByTheMeshErrorOnly) {
    // At 0.1 h_max from the disturbance node the pair loses its own node: the plant jumps there
    // by a discretization-size amount: measured 3.3e-4 relative in the first five participations
    // on 10 elements (the optimizer sees a small step in J there).
    BeamConfig c = unit_beam(10, EndSupport::simply_supported, EndSupport::simply_supported, 10);
    c.pairs = {{"pair1", 0.36, false, {}}};
    c.disturbances = {{"d1", 0.35}};
    const BeamModel model(c);
    const ModalPlant node = model.modal_plant(Vec::Constant(1, 0.36 + 1e-9), false);
    const ModalPlant inside = model.modal_plant(Vec::Constant(1, 0.36 - 1e-9), false);
    const double jump = relative_difference(node.control_input.value.topRows(5), inside.control_input.value.topRows(5));
    std::printf("    relative jump of the first 5 participations at the node/embedded switch: %.2e\n", jump);
    EXPECT_LT(jump, 1e-3);
}
