// beam_fe config: the keys are read through the engine's validation (as the host does), and every
// check the declarations cannot make is one clear ConfigError naming the key.
#include "beam_fe/beam_model.hpp"
#include "flexloc/engine/config.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace flexloc;
using namespace flexloc::fe;

namespace {
StructureSetup setup_from(const std::string& toml) {
    const engine::Config config = engine::Config::parse(toml, "test.toml");
    StructureSetup setup;
    setup.structure = config.parameters("structure", beam_options().specs());
    for (int i = 0; i < config.array_size("actuator"); ++i)
        setup.pairs.push_back(config.array_entry("actuator", i, beam_pair_options().specs()));
    for (int i = 0; i < config.array_size("disturbance"); ++i)
        setup.disturbances.push_back(config.array_entry("disturbance", i, beam_disturbance_options().specs(), {"weight"}));
    return setup;
}

std::string config_error(const std::string& toml) {
    try {
        beam_config_from(setup_from(toml));
    } catch (const ConfigError& e) {
        return e.what();
    }
    return "";
}

const char* kBeam61 = R"(
[structure]
plugin = "beam_fe"
length = 1.0
EI = 1.0
rhoA = 1.0
modes = 10
elements = 10
[[actuator]]
position = 0.25
[[actuator]]
position = 0.65
[[disturbance]]
position = 0.35
weight = 10.0
)";
}  // namespace

TEST(BeamFeConfig, ThesisBeamBuildsAndMatchesTheAnalyticFrequencies) {
    const BeamModel model(beam_config_from(setup_from(kBeam61)));
    EXPECT_EQ(model.design_variables(), (std::vector<std::string>{"pair1.x", "pair2.x"}));
    const ModalPlant p = model.modal_plant(model.initial_design(), false);
    ASSERT_EQ(p.modes(), 10);
    EXPECT_NEAR(p.omega.value(0), M_PI * M_PI, 1e-4 * M_PI * M_PI);
    EXPECT_EQ(p.error_output.value.rows(), 3);
    EXPECT_EQ(p.error_labels[2], "w(d1)");
}

TEST(BeamFeConfig, MaterialAndSectionGiveEIAndRhoA) {
    const BeamConfig c = beam_config_from(setup_from(R"(
[structure]
E = 7.0e10
rho = 7850.0
thickness = 0.01
width = 0.005
[[actuator]]
position = 0.3
)"));
    EXPECT_NEAR(c.EI, 7e10 * 0.005 * 1e-6 / 12.0, 1e-9);
    EXPECT_NEAR(c.rhoA, 7850.0 * 0.005 * 0.01, 1e-12);
}

TEST(BeamFeConfig, PairOutsideTheBeamIsNamed) {
    const std::string e = config_error(std::string(kBeam61) + "[[actuator]]\nposition = 1.2\n");
    EXPECT_NE(e.find("actuator[3].position"), std::string::npos) << e;
    EXPECT_NE(e.find("outside the beam"), std::string::npos) << e;
}

TEST(BeamFeConfig, PatchLargerThanTheBeamOrReachingPastItsEnd) {
    const std::string big = config_error("[structure]\nlength = 1.0\n[[actuator]]\ntype = \"patch\"\nposition = 0.0\npatch_length = 1.5\n");
    EXPECT_NE(big.find("does not fit"), std::string::npos) << big;
    const std::string past = config_error("[structure]\nlength = 1.0\n[[actuator]]\ntype = \"patch\"\nposition = 0.95\n");
    EXPECT_NE(past.find("beyond the beam end"), std::string::npos) << past;
}

TEST(BeamFeConfig, NonPositiveThicknessOrDampingIsRejected) {
    EXPECT_NE(config_error("[structure]\nthickness = 0.0\n[[actuator]]\nposition = 0.3\n").find("thickness"), std::string::npos);
    EXPECT_NE(config_error("[structure]\nthickness = -0.01\n[[actuator]]\nposition = 0.3\n").find("thickness"), std::string::npos);
    EXPECT_NE(config_error("[structure]\ndamping = 0.0\n[[actuator]]\nposition = 0.3\n").find("damping"), std::string::npos);
}

TEST(BeamFeConfig, MoreModesThanDofs) {
    const std::string e = config_error("[structure]\nelements = 2\nmodes = 20\n[[actuator]]\nposition = 0.3\n");
    EXPECT_NE(e.find("structure.modes"), std::string::npos) << e;
    EXPECT_NE(e.find("free DOFs"), std::string::npos) << e;
}

TEST(BeamFeConfig, DisturbanceOnAPatchEdge) {
    const std::string e = config_error(
        "[structure]\n[[actuator]]\ntype = \"patch\"\nposition = 0.25\npatch_length = 0.1\n[[disturbance]]\nposition = 0.35\n");
    EXPECT_NE(e.find("disturbance[1].position"), std::string::npos) << e;
    EXPECT_NE(e.find("edge"), std::string::npos) << e;
}
