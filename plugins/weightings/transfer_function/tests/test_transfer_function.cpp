// The transfer_function weighting plugin: the weights it reads from a case give the generalized
// plant of the SDK's TransferFunctionWeighting, and a bad weight is a ConfigError at its key.
#include "channel_weights.hpp"
#include "synthetic_plant.hpp"

#include <gtest/gtest.h>

namespace {

using namespace flexloc;

// The setup of the synthetic two-pair plant (one disturbance, three errors) with the
// synthetic_weights() of the controller tests written as config values.
WeightingSetup synthetic_setup(const TransferFunction& dist) {
    WeightingSetup s;
    s.parameters = ParameterSet("weights", {"case.toml", 20, 1});
    s.parameters.set("error", TransferFunction{{1.0}, {1.0}});
    s.parameters.set("control", TransferFunction{{0.4}, {1.0}});
    s.parameters.set("sensor_noise", TransferFunction{{1e-3}, {1.0}});
    ParameterSet d("disturbance[1]", {"case.toml", 12, 1});
    d.set("weight", dist, SourceLocation{"case.toml", 14, 10});
    s.disturbances.push_back(d);
    Vec x(2);
    x << 0.3, 0.7;
    s.start = test_support::synthetic_modal_plant(x, false);
    return s;
}

TEST(TransferFunctionWeighting, GivesTheSdkPlantOfTheConfiguredWeights) {
    const auto w = weightings::make_transfer_function_weighting(synthetic_setup({{10.0}, {0.03, 1.0}}));
    const SignalWeights sw = w->signal_weights();
    ASSERT_EQ(sw.disturbance.size(), 1u);
    EXPECT_EQ(sw.disturbance[0].den, (std::vector<double>{0.03, 1.0}));
    EXPECT_EQ(sw.error.size(), 3u);         // n_e of the start plant
    EXPECT_EQ(sw.control.size(), 2u);       // n_u
    EXPECT_EQ(sw.sensor_noise.size(), 2u);  // n_y
    EXPECT_EQ(sw.control[1].num, (std::vector<double>{0.4}));
    EXPECT_TRUE(w->notes().empty());

    Vec x(2);
    x << 0.45, 0.2;
    const ModalPlant m = test_support::synthetic_modal_plant(x, true);
    const GeneralizedPlant got = w->generalized_plant(m);
    const GeneralizedPlant want = TransferFunctionWeighting(test_support::synthetic_weights()).generalized_plant(m);
    EXPECT_EQ(got.A.value, want.A.value);
    EXPECT_EQ(got.B1.value, want.B1.value);
    EXPECT_EQ(got.C1.value, want.C1.value);
    EXPECT_EQ(got.D21.value, want.D21.value);
    ASSERT_EQ(got.A.d.size(), 2u);
    EXPECT_EQ(got.B1.d[1], want.B1.d[1]);
}

TEST(TransferFunctionWeighting, NegativeOrUnstableWeightIsAConfigErrorAtItsKey) {
    try {
        weightings::make_transfer_function_weighting(synthetic_setup({{10.0}, {0.03, -1.0}}));  // pole at +33
        FAIL() << "an unstable W_dist was accepted";
    } catch (const ConfigError& e) {
        EXPECT_EQ(e.key(), "disturbance[1].weight");
        EXPECT_EQ(e.where().line, 14);
        EXPECT_NE(std::string(e.what()).find("not stable"), std::string::npos) << e.what();
    }
    WeightingSetup s = synthetic_setup({{10.0}, {0.03, 1.0}});
    s.parameters.set("error", TransferFunction{{-1.0}, {1.0}}, SourceLocation{"case.toml", 21, 1});
    try {
        weightings::make_transfer_function_weighting(s);
        FAIL() << "a negative W_er was accepted";
    } catch (const ConfigError& e) {
        EXPECT_EQ(e.key(), "weights.error");
        EXPECT_EQ(e.where().line, 21);
        EXPECT_NE(e.problem().find("negative"), std::string::npos) << e.what();
    }
}

}  // namespace
