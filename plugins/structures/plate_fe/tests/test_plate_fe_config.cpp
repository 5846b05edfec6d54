// plate_fe config: keys read through the engine's validation; one clear ConfigError per bad input.
#include "flexloc/engine/config.hpp"
#include "plate_fe/plate_model.hpp"

#include <gtest/gtest.h>

using namespace flexloc;
using namespace flexloc::fe;

namespace {
StructureSetup setup_from(const std::string& toml) {
    const engine::Config config = engine::Config::parse(toml, "test.toml");
    StructureSetup setup;
    setup.structure = config.parameters("structure", plate_options().specs());
    for (int i = 0; i < config.array_size("actuator"); ++i)
        setup.pairs.push_back(config.array_entry("actuator", i, plate_pair_options().specs()));
    for (int i = 0; i < config.array_size("disturbance"); ++i)
        setup.disturbances.push_back(config.array_entry("disturbance", i, plate_disturbance_options().specs(), {"weight"}));
    return setup;
}

std::string config_error(const std::string& toml) {
    try {
        plate_config_from(setup_from(toml));
    } catch (const ConfigError& e) {
        return e.what();
    }
    return "";
}

const std::string kPlate62 = R"(
[structure]
plugin = "plate_fe"
length_x = 2.4
length_y = 2.4
thickness = 0.005
E = 21.0e10
rho = 7800.0
nu = 0.3
modes = 50
elements_x = 7
elements_y = 7
[[actuator]]
x = 0.6
y = 1.56
[[disturbance]]
x = 1.2
y = 1.92
weight = 1.0
)";
const std::string kPatch = "[structure]\n[[actuator]]\ntype = \"patch\"\nx = 0.6\ny = 0.6\n";
}  // namespace

TEST(PlateFeConfig, ThesisPlateBuilds) {
    const PlateModel model(plate_config_from(setup_from(kPlate62)));
    EXPECT_EQ(model.design_variables(), (std::vector<std::string>{"pair1.x", "pair1.y"}));
    const ModalPlant p = model.modal_plant(model.initial_design(), false);
    EXPECT_EQ(p.modes(), 50);
    EXPECT_GT(model.free_dofs(model.initial_design()), 150);
}

TEST(PlateFeConfig, PairOrPatchOutsideThePlate) {
    std::string e = config_error("[structure]\n[[actuator]]\nx = 2.5\ny = 1.0\n");
    EXPECT_NE(e.find("actuator[1].x"), std::string::npos) << e;
    e = config_error("[structure]\n[[actuator]]\ntype = \"patch\"\nx = 0.5\ny = 2.3\n");
    EXPECT_NE(e.find("actuator[1].y"), std::string::npos) << e;
    EXPECT_NE(e.find("patch"), std::string::npos) << e;
}

TEST(PlateFeConfig, PatchLargerThanThePlate) {
    const std::string e = config_error(kPatch + "patch_length_x = 3.0\n");
    EXPECT_NE(e.find("does not fit"), std::string::npos) << e;
}

TEST(PlateFeConfig, NonPositiveThickness) {
    EXPECT_NE(config_error("[structure]\nthickness = 0.0\n[[actuator]]\nx = 1.0\ny = 1.0\n").find("thickness"), std::string::npos);
    EXPECT_NE(config_error("[structure]\nthickness = -1.0\n[[actuator]]\nx = 1.0\ny = 1.0\n").find("thickness"), std::string::npos);
}

TEST(PlateFeConfig, PoissonRatioOutsideItsRange) {
    EXPECT_NE(config_error("[structure]\nnu = 0.5\n[[actuator]]\nx = 1.0\ny = 1.0\n").find("structure.nu"), std::string::npos);
    EXPECT_NE(config_error("[structure]\nnu = -1.0\n[[actuator]]\nx = 1.0\ny = 1.0\n").find("nu"), std::string::npos);
    EXPECT_EQ(config_error("[structure]\nnu = 0.49\n[[actuator]]\nx = 1.0\ny = 1.0\n"), "");
}

TEST(PlateFeConfig, MoreModesThanDofs) {
    const std::string e = config_error("[structure]\nelements_x = 1\nelements_y = 1\nmodes = 60\n[[actuator]]\nx = 1.0\ny = 1.0\n");
    EXPECT_NE(e.find("structure.modes"), std::string::npos) << e;
}

TEST(PlateFeConfig, DisturbanceOnAPatchEdge) {
    const std::string e = config_error(kPatch + "[[disturbance]]\nx = 0.84\ny = 0.7\n");
    EXPECT_NE(e.find("disturbance[1].x"), std::string::npos) << e;
    EXPECT_NE(e.find("edge"), std::string::npos) << e;
    // inside the patch, off its edges: fine (the patch elements are split, Sec. 5.4)
    EXPECT_EQ(config_error(kPatch + "[[disturbance]]\nx = 0.7\ny = 0.7\n"), "");
}
