// First modal form, modal weight realization, generalized plant and block diagonalization.
#include "finite_difference.hpp"
#include "synthetic_plant.hpp"

#include "flexloc/errors.hpp"
#include "flexloc/modal.hpp"
#include "flexloc/weights.hpp"

#include <gtest/gtest.h>

#include <complex>

using namespace flexloc;
using cd = std::complex<double>;
using CMat = Eigen::MatrixXcd;

namespace {

CMat frequency_response(const Mat& A, const Mat& B, const Mat& C, const Mat& D, cd s) {
    const long n = A.rows();
    CMat sI_A = s * CMat::Identity(n, n) - A.cast<cd>();
    return C.cast<cd>() * sI_A.partialPivLu().solve(B.cast<cd>()) + D.cast<cd>();
}

cd tf_value(const TransferFunction& tf, cd s) {
    auto pv = [&](const std::vector<double>& c) {
        cd v = 0;
        for (double ci : c) v = v * s + ci;
        return v;
    };
    return pv(tf.num) / pv(tf.den);
}

const TransferFunction lowpass{{10.0}, {0.03, 1.0}};
// Sec. 6.1.3 bandpass (the printed "2.417^6" is 2.417e6)
const TransferFunction bandpass{{16.0, 0.0, 0.0}, {1.0, 5.657, 3125.0, 8794.0, 2.417e6}};

SignalWeights thesis_weights(int nd, int nu, int ne, const TransferFunction& dist) {
    SignalWeights w;
    w.disturbance.assign(nd, dist);
    w.sensor_noise.assign(nu, TransferFunction{{1e-5}, {1.0}});
    w.error.assign(ne, TransferFunction{{1.0}, {1.0}});
    w.control.assign(nu, TransferFunction{{1.0 / 2.5}, {1.0}});
    return w;
}

// b = block_diagonalize(g): A exactly block diagonal in the listed blocks, and the same input/output
// behaviour from [w; u] to [z; y] (a state transformation) at frequencies around the modes.
void expect_block_diagonal_with_the_same_transfer_function(const GeneralizedPlant& g, const GeneralizedPlant& b) {
    Mat off = b.A.value;
    for (const ModalBlock& blk : b.blocks) off.block(blk.offset, blk.offset, blk.size, blk.size).setZero();
    EXPECT_EQ(off.norm(), 0.0);
    Mat Bg(g.states(), g.B1.value.cols() + g.B2.value.cols()), Bb = Bg;
    Bg << g.B1.value, g.B2.value;
    Bb << b.B1.value, b.B2.value;
    Mat Cg(g.C1.value.rows() + g.C2.value.rows(), g.states()), Cb = Cg;
    Cg << g.C1.value, g.C2.value;
    Cb << b.C1.value, b.C2.value;
    const Mat D = Mat::Zero(Cg.rows(), Bg.cols());
    for (double om : {0.1, 0.5, 1.0, 4.0, 9.0, 39.5, 100.0}) {
        const CMat Gg = frequency_response(g.A.value, Bg, Cg, D, cd(0, om));
        const CMat Gb = frequency_response(b.A.value, Bb, Cb, D, cd(0, om));
        EXPECT_LT((Gg - Gb).norm(), 1e-9 * Gg.norm()) << "omega = " << om;
    }
}

}  // namespace

TEST(RealizeModal, MatchesTransferFunction) {
    for (const TransferFunction& tf : {lowpass, bandpass, TransferFunction{{2.0, 3.0}, {1.0, 4.0}},
                                       TransferFunction{{0.5}, {1.0}}, TransferFunction{{1.0, 2.0, 5.0}, {1.0, 3.0, 2.0}}}) {
        const StateSpace ss = realize_modal(tf);
        const std::vector<double> grid = {0.0, 0.3, 1.0, 7.0, 38.0, 41.0, 300.0};
        // Errors relative to the largest gain on the grid: far below the peak a partial-fraction
        // realization sums large residues to a tiny value (the bandpass at s ~ 0), a conditioning
        // limit of any modal realization, not an error of this one.
        double peak = 0.0;
        for (double w : grid) peak = std::max(peak, std::abs(tf_value(tf, cd(0.01, w))));
        for (double w : grid) {
            const cd s(0.01, w);
            const cd want = tf_value(tf, s);
            const cd got = frequency_response(ss.A, ss.B, ss.C, ss.D, s)(0, 0);
            EXPECT_LT(std::abs(got - want) / peak, 1e-12) << "w = " << w;
        }
    }
}

TEST(RealizeModal, BlocksAreFirstModalForm) {
    const StateSpace ss = realize_modal(bandpass);
    ASSERT_EQ(ss.A.rows(), 4);
    const auto blocks = modal_blocks_of(ss.A, BlockOrigin::disturbance_weight, 0, 0);
    ASSERT_EQ(blocks.size(), 2u);
    for (const ModalBlock& b : blocks) {
        EXPECT_EQ(b.size, 2);
        const int o = b.offset;
        EXPECT_DOUBLE_EQ(ss.A(o, o), 0.0);
        EXPECT_DOUBLE_EQ(ss.A(o + 1, o), -ss.A(o, o + 1));
        EXPECT_LT(ss.A(o + 1, o + 1), 0.0);
        EXPECT_DOUBLE_EQ(ss.B(o, 0), 0.0);  // input on the second state
    }
    // Off-block entries are zero.
    EXPECT_EQ(ss.A.block(0, 2, 2, 2).norm(), 0.0);
    EXPECT_EQ(ss.A.block(2, 0, 2, 2).norm(), 0.0);
}

TEST(RealizeModal, RefusesBadWeights) {
    auto condition = [](const TransferFunction& tf) {
        try {
            realize_modal(tf);
        } catch (const NumericalError& e) {
            return e.condition();
        }
        return std::string("none");
    };
    EXPECT_EQ(condition({{1.0}, {1.0, 2.0, 1.0}}), "weight_repeated_poles");  // (s + 1)^2
    EXPECT_EQ(condition({{1.0}, {1.0, -1.0}}), "weight_unstable");
    EXPECT_EQ(condition({{1.0, 0.0, 0.0}, {1.0, 1.0}}), "weight_improper");
    EXPECT_EQ(condition({{1.0}, {0.0}}), "weight_invalid");
}

TEST(FirstModalForm, DerivativesMatchFiniteDifferences) {
    const Vec x = (Vec(2) << 0.31, 0.77).finished();
    const ModalStateSpace m = first_modal_form(test_support::synthetic_modal_plant(x, true));
    auto at = [](const Vec& y) { return first_modal_form(test_support::synthetic_modal_plant(y, false)); };
    for (int k = 0; k < 2; ++k) {
        EXPECT_LT(test_support::fd_relative_error([&](const Vec& y) { return at(y).A.value; }, x, k, m.A.d[k]), 1e-8);
        EXPECT_LT(test_support::fd_relative_error([&](const Vec& y) { return at(y).B2.value; }, x, k, m.B2.d[k]), 1e-8);
        EXPECT_LT(test_support::fd_relative_error([&](const Vec& y) { return at(y).C1.value; }, x, k, m.C1.d[k]), 1e-8);
        EXPECT_LT(test_support::fd_relative_error([&](const Vec& y) { return at(y).C2.value; }, x, k, m.C2.d[k]), 1e-8);
    }
    // Collocated rate sensors: C_m2 = B_m2' Omega^2 (proof of Lemma 4.1.2).
    Vec w2(8);
    for (int i = 0; i < 4; ++i) w2[2 * i] = w2[2 * i + 1] = std::pow(test_support::synthetic_modal_plant(x, false).omega.value[i], 2);
    EXPECT_LT((m.C2.value - m.B2.value.transpose() * w2.asDiagonal()).norm(), 1e-12 * m.C2.value.norm());
}

class BlockDiagonalization : public ::testing::TestWithParam<int> {};

TEST_P(BlockDiagonalization, KeepsTransferFunctionsAndDiagonalizes) {
    const TransferFunction dist = GetParam() == 0 ? lowpass : bandpass;
    SignalWeights w = thesis_weights(1, 2, 3, dist);
    w.error[2] = TransferFunction{{2.0}, {0.5, 1.0}};  // a dynamic error weight too
    const Vec x = (Vec(2) << 0.25, 0.65).finished();
    const GeneralizedPlant g = TransferFunctionWeighting(w).generalized_plant(test_support::synthetic_modal_plant(x, true));
    const GeneralizedPlant b = block_diagonalize(g);
    ASSERT_TRUE(b.block_diagonal);
    expect_block_diagonal_with_the_same_transfer_function(g, b);
    // Derivatives against central differences. 1e-6: the bandpass' coefficients span 1 to 2.4e6,
    // so the differences lose about 7 digits to cancellation.
    auto at = [&](const Vec& y) { return block_diagonalize(TransferFunctionWeighting(w).generalized_plant(test_support::synthetic_modal_plant(y, false))); };
    for (int k = 0; k < 2; ++k) {
        EXPECT_LT(test_support::fd_relative_error([&](const Vec& y) { return at(y).B1.value; }, x, k, b.B1.d[k]), 1e-6);
        EXPECT_LT(test_support::fd_relative_error([&](const Vec& y) { return at(y).B2.value; }, x, k, b.B2.d[k]), 1e-6);
        EXPECT_LT(test_support::fd_relative_error([&](const Vec& y) { return at(y).C1.value; }, x, k, b.C1.d[k]), 1e-6);
        EXPECT_LT(test_support::fd_relative_error([&](const Vec& y) { return at(y).C2.value; }, x, k, b.C2.d[k]), 1e-6);
        EXPECT_LT(test_support::fd_relative_error([&](const Vec& y) { return at(y).A.value; }, x, k, b.A.d[k]), 1e-6);
    }
}

INSTANTIATE_TEST_SUITE_P(LowpassAndBandpass, BlockDiagonalization, ::testing::Values(0, 1));

TEST(BlockDiagonalization, PlantRowsOfB1BecomeWeightedParticipation) {
    // DESIGN.md §2: with x_m' = x_m + Y x_w the plant's B1 rows become W(A_i) b_i, the weight
    // evaluated at the mode's own 2x2 state matrix: for W = D + r/(s - a),
    // B_i' = (D I + r (A_i - a I)^-1) B_i.
    SignalWeights w = thesis_weights(1, 2, 3, lowpass);
    const Vec x = (Vec(2) << 0.25, 0.65).finished();
    const ModalPlant mp = test_support::synthetic_modal_plant(x, false);
    const GeneralizedPlant b = block_diagonalize(TransferFunctionWeighting(w).generalized_plant(mp));
    const ModalStateSpace m = first_modal_form(mp);
    const double a = -1.0 / 0.03, r = 10.0 / 0.03;
    for (int i = 0; i < mp.modes(); ++i) {
        const Mat Ai = m.A.value.block(2 * i, 2 * i, 2, 2);
        const Mat want = r * (Ai - a * Mat::Identity(2, 2)).inverse() * m.B1.value.block(2 * i, 0, 2, 1);
        const Mat got = b.B1.value.block(2 * i, 0, 2, 1);
        EXPECT_LT((got - want).norm(), 1e-12 * want.norm()) << "mode " << i + 1;
    }
    // The weight state's own row is the weight's input matrix, unchanged.
    EXPECT_DOUBLE_EQ(b.B1.value(8, 0), realize_modal(lowpass).B(0, 0));
}

namespace {

// The synthetic plant with its disturbance input moving along x_0 only and its error output fixed
// (independent of x): derivative directions that leave B_m1 or C_m1 alone, and (x_1) one that
// leaves the weighted A alone whenever the error weights are static.
ModalPlant plant_with_fixed_errors(const Vec& x, bool derivatives) {
    ModalPlant p = test_support::synthetic_modal_plant(x, derivatives);
    const long N = p.modes();
    Mat errors(p.error_output.value.rows(), N);
    for (long i = 0; i < errors.rows(); ++i)
        for (long j = 0; j < N; ++j) errors(i, j) = std::cos(0.3 * (i + 1) * (j + 1));
    p.error_output.value = errors;
    const Mat disturbance = p.disturbance_input.value;
    p.disturbance_input.value *= 1.0 + 0.3 * x[0];
    for (std::size_t k = 0; k < p.error_output.d.size(); ++k) {
        p.error_output.d[k].setZero();
        p.disturbance_input.d[k] = k == 0 ? Mat(0.3 * disturbance) : Mat(Mat::Zero(disturbance.rows(), disturbance.cols()));
    }
    return p;
}

// Distinct static error weights next to a dynamic one: D_er = diag(2, 0.5, 0) (the dynamic
// weight is strictly proper), so a transposed or dense use of the weights' D would show; a
// disturbance weight (s + 10) / (0.03 s + 1) with both a state and a feedthrough D_dist.
SignalWeights mixed_error_weights() {
    SignalWeights w = thesis_weights(1, 2, 3, TransferFunction{{1.0, 10.0}, {0.03, 1.0}});
    w.error = {TransferFunction{{2.0}, {1.0}}, TransferFunction{{0.5}, {1.0}}, TransferFunction{{2.0}, {0.5, 1.0}}};
    return w;
}

// Every derivative of `plant` (at x) against central differences of at(y), to `tolerance` relative.
template <class At>
void expect_derivatives_match_finite_differences(const At& at, const Vec& x, const GeneralizedPlant& plant,
                                                 double tolerance = 1e-8) {
    for (int k = 0; k < plant.design_size(); ++k) {
        SCOPED_TRACE(::testing::Message() << "k " << k);
        EXPECT_LT(test_support::fd_relative_error([&](const Vec& y) { return at(y).A.value; }, x, k, plant.A.d[k]), tolerance);
        EXPECT_LT(test_support::fd_relative_error([&](const Vec& y) { return at(y).B1.value; }, x, k, plant.B1.d[k]), tolerance);
        EXPECT_LT(test_support::fd_relative_error([&](const Vec& y) { return at(y).B2.value; }, x, k, plant.B2.d[k]), tolerance);
        EXPECT_LT(test_support::fd_relative_error([&](const Vec& y) { return at(y).C1.value; }, x, k, plant.C1.d[k]), tolerance);
        EXPECT_LT(test_support::fd_relative_error([&](const Vec& y) { return at(y).C2.value; }, x, k, plant.C2.d[k]), tolerance);
    }
}

}  // namespace

TEST(GeneralizedPlant, DerivativesMatchFiniteDifferencesWhereInputsOrOutputsStayFixed) {
    // (2.52)-(2.56) per derivative direction: the products with the disturbance and error weights
    // are skipped where B_m1 or C_m1 does not move, and must still match central differences
    // (the synthetic plant: errors move, the disturbance does not; plant_with_fixed_errors: the
    // disturbance moves along x_0, the errors stay).
    const Vec x = (Vec(2) << 0.25, 0.65).finished();
    const TransferFunctionWeighting weighting(mixed_error_weights());
    for (const bool fixed_errors : {false, true}) {
        auto modal = [&](const Vec& y, bool derivatives) {
            return fixed_errors ? plant_with_fixed_errors(y, derivatives) : test_support::synthetic_modal_plant(y, derivatives);
        };
        SCOPED_TRACE(::testing::Message() << "fixed errors " << fixed_errors);
        const GeneralizedPlant g = weighting.generalized_plant(modal(x, true));
        expect_derivatives_match_finite_differences([&](const Vec& y) { return weighting.generalized_plant(modal(y, false)); },
                                                    x, g);
        // The disturbance enters A through B_m1 C_dist (rows of the 8 modal states, column of
        // the weight state 8) and B1 through B_m1 D_dist; the errors C1 through D_er C_m1.
        if (fixed_errors) {
            // Nothing but the pairs' columns of B2 and rows of C2 moves along x_1.
            EXPECT_EQ(g.A.d[1].norm(), 0.0);
            EXPECT_EQ(g.B1.d[1].norm(), 0.0);
            EXPECT_EQ(g.C1.d[1].norm(), 0.0);
            EXPECT_GT(g.A.d[0].block(0, 8, 8, 1).norm(), 0.0);
            EXPECT_GT(g.B1.d[0].norm(), 0.0);
        } else {
            // B_m1 = L_w / omega moves along x_0 with omega only; the errors move along both.
            EXPECT_EQ(g.A.d[1].block(0, 8, 8, 1).norm(), 0.0);
            EXPECT_EQ(g.B1.d[1].norm(), 0.0);
            EXPECT_GT(g.C1.d[1].norm(), 0.0);
        }
    }
}

TEST(BlockDiagonalization, DirectionsThatLeaveAAloneKeepTheirDerivatives) {
    // Along x_1 the weighted A of plant_with_fixed_errors does not move (omega depends on x_0 only,
    // the disturbance moves along x_0 only, the errors not at all), so block_diagonalize forms no
    // dT there: d(T B) = T dB and d(C T^-1) = dC T^-1. Along x_0 it does move. Both against central
    // differences, with a dynamic error weight (so T couples the error weight to the modes) and
    // with static ones.
    const Vec x = (Vec(2) << 0.25, 0.65).finished();
    for (const bool dynamic_error_weight : {true, false}) {
        SCOPED_TRACE(::testing::Message() << "dynamic error weight " << dynamic_error_weight);
        SignalWeights w = mixed_error_weights();
        if (!dynamic_error_weight) w.error[2] = TransferFunction{{3.0}, {1.0}};
        const TransferFunctionWeighting weighting(w);
        const GeneralizedPlant g = weighting.generalized_plant(plant_with_fixed_errors(x, true));
        ASSERT_EQ(g.A.d[1].norm(), 0.0);
        ASSERT_GT(g.A.d[0].norm(), 0.0);
        const GeneralizedPlant b = block_diagonalize(g);
        EXPECT_EQ(b.A.d[1].norm(), 0.0);
        expect_derivatives_match_finite_differences(
            [&](const Vec& y) { return block_diagonalize(weighting.generalized_plant(plant_with_fixed_errors(y, false))); }, x, b);
    }
}

TEST(BlockDiagonalization, InPlaceIsASimilarityWithExactDerivativesOnTheWeightChain) {
    // block_diagonalize(GeneralizedPlant&&) transforms its argument in place (the const& overload
    // copies, then calls it), on the chain disturbance weight -> modes -> dynamic error weight,
    // where the order in which the block columns of B <- T B are overwritten matters: a wrong
    // order leaves A block diagonal but changes the transfer function or the derivatives.
    SignalWeights w = thesis_weights(1, 2, 3, bandpass);
    w.error[2] = TransferFunction{{2.0}, {0.5, 1.0}};
    const Vec x = (Vec(2) << 0.25, 0.65).finished();
    auto chain = [&](const Vec& y, bool derivatives) {
        return TransferFunctionWeighting(w).generalized_plant(test_support::synthetic_modal_plant(y, derivatives));
    };
    const GeneralizedPlant g = chain(x, true);
    const GeneralizedPlant b = block_diagonalize(GeneralizedPlant(g));
    ASSERT_TRUE(b.block_diagonal);
    expect_block_diagonal_with_the_same_transfer_function(g, b);
    // 1e-6: as in KeepsTransferFunctionsAndDiagonalizes, the bandpass' coefficients span 1 to
    // 2.4e6, so the central differences lose about 7 digits to cancellation.
    expect_derivatives_match_finite_differences([&](const Vec& y) { return block_diagonalize(chain(y, false)); }, x, b,
                                                1e-6);
}

TEST(BlockDiagonalization, RefusesWeightPoleOnStructuralMode) {
    // A weight whose complex poles coincide with mode 2 (omega = 4, zeta = 0.01) cannot be separated.
    const double w0 = 4.0, z = 0.01;
    SignalWeights w = thesis_weights(1, 2, 3, TransferFunction{{1.0}, {1.0, 2 * z * w0, w0 * w0}});
    const Vec x = (Vec(2) << 0.0, 0.65).finished();  // x0 = 0 keeps omega_2 = 4 exactly
    const GeneralizedPlant g = TransferFunctionWeighting(w).generalized_plant(test_support::synthetic_modal_plant(x, false));
    try {
        block_diagonalize(g);
        FAIL() << "expected repeated_eigenvalues";
    } catch (const NumericalError& e) {
        EXPECT_EQ(e.condition(), "repeated_eigenvalues");
        EXPECT_NE(std::string(e.what()).find("disturbance weight 1"), std::string::npos) << e.what();
    }
}
