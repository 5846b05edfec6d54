// The host's checks of what plugins return (engine/plugin_contract.hpp): every rule fires on a
// plant or evaluation that breaks it, names the plugin and the rule, and a good one passes.
#include "engine/plugin_contract.hpp"

#include "synthetic_plant.hpp"

#include "flexloc/errors.hpp"

#include <gtest/gtest.h>

#include <functional>
#include <limits>
#include <string>

using flexloc::Evaluation;
using flexloc::EvaluationRequest;
using flexloc::ModalPlant;
using flexloc::Vec;
using flexloc::engine::check_design_space;
using flexloc::engine::check_evaluation;
using flexloc::engine::check_modal_plant;
using flexloc::test_support::synthetic_modal_plant;

namespace {

const Vec kX = (Vec(2) << 0.3, 0.7).finished();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The message of the flexloc::Error `f` throws, "" (and a failure) when it throws none, and
// whether it was a NumericalError.
struct Thrown {
    std::string message;
    bool numerical = false;
};
Thrown thrown_by(const std::function<void()>& f) {
    try {
        f();
    } catch (const flexloc::NumericalError& e) {
        EXPECT_EQ(e.condition(), "plugin_value_not_finite");
        return {e.what(), true};
    } catch (const flexloc::Error& e) {
        return {e.what(), false};
    }
    ADD_FAILURE() << "expected a flexloc::Error";
    return {};
}

// Expects a shape-rule Error naming plugin "beam" and `rule`, containing `detail`.
void expect_rule(const ModalPlant& plant, bool derivatives, const std::string& rule, const std::string& detail) {
    const Thrown t = thrown_by([&] { check_modal_plant("beam", plant, 2, derivatives); });
    EXPECT_FALSE(t.numerical) << t.message;
    EXPECT_NE(t.message.find("structure plugin 'beam' broke the plugin contract (rule " + rule + ")"), std::string::npos)
        << t.message;
    EXPECT_NE(t.message.find(detail), std::string::npos) << t.message;
}

}  // namespace

TEST(PluginContract, AGoodPlantPassesWithAndWithoutDerivatives) {
    EXPECT_NO_THROW(check_modal_plant("beam", synthetic_modal_plant(kX, true), 2, true));
    EXPECT_NO_THROW(check_modal_plant("beam", synthetic_modal_plant(kX, false), 2, false));
    // Derivatives that were not requested may still be given in full.
    EXPECT_NO_THROW(check_modal_plant("beam", synthetic_modal_plant(kX, true), 2, false));
}

TEST(PluginContract, MissingOrShortDerivativeLists) {
    ModalPlant p = synthetic_modal_plant(kX, true);
    p.control_input.d.clear();
    expect_rule(p, true, "modal_plant.derivatives", "control_input carries 0 derivatives, expected 2");
    p = synthetic_modal_plant(kX, true);
    p.omega.d.pop_back();
    expect_rule(p, true, "modal_plant.derivatives", "omega carries 1 derivatives, expected 2");
    p = synthetic_modal_plant(kX, true);
    p.error_output.d.pop_back();
    expect_rule(p, false, "modal_plant.derivatives", "error_output carries 1 derivatives, expected none (not requested) or 2");
    p = synthetic_modal_plant(kX, true);
    p.sensor_output.d[1].resize(1, 4);
    expect_rule(p, true, "modal_plant.derivative_shape", "dsensor_output/dx1 is 1 x 4, expected 2 x 4");
}

TEST(PluginContract, MatrixShapes) {
    ModalPlant p = synthetic_modal_plant(kX, false);
    p.zeta.resize(3);
    expect_rule(p, false, "modal_plant.shape", "zeta has 3 entries for 4 modes");
    p = synthetic_modal_plant(kX, false);
    p.control_input.value.resize(3, 2);
    expect_rule(p, false, "modal_plant.shape", "control_input is 3 x 2, expected 4 x 2");
    p = synthetic_modal_plant(kX, false);
    p.sensor_output.value.resize(1, 4);
    expect_rule(p, false, "modal_plant.shape", "sensor_output is 1 x 4, expected 2 x 4");
    p = synthetic_modal_plant(kX, false);
    p.error_output.value.resize(3, 5);
    expect_rule(p, false, "modal_plant.shape", "error_output is 3 x 5, expected 3 x 4");
    p = synthetic_modal_plant(kX, false);
    p.disturbance_input.value.resize(2, 1);
    expect_rule(p, false, "modal_plant.shape", "disturbance_input is 2 x 1, expected 4 x 1");
    expect_rule(ModalPlant{}, false, "modal_plant.shape", "omega is empty");
    p = synthetic_modal_plant(kX, false);
    p.pair_labels = {"pair1"};
    expect_rule(p, false, "modal_plant.labels", "pair_labels has 1 names for 2 channels");
}

TEST(PluginContract, PhysicalRules) {
    ModalPlant p = synthetic_modal_plant(kX, false);
    p.omega.value[2] = 0.0;
    expect_rule(p, false, "modal_plant.omega_positive", "omega[2] = 0");
    p = synthetic_modal_plant(kX, false);
    p.zeta[1] = -0.01;
    expect_rule(p, false, "modal_plant.zeta_nonnegative", "zeta[1] = -0.01");
}

TEST(PluginContract, NonFiniteValuesAreNumericalErrors) {
    ModalPlant p = synthetic_modal_plant(kX, true);
    p.control_input.value(1, 0) = kNaN;
    Thrown t = thrown_by([&] { check_modal_plant("beam", p, 2, true); });
    EXPECT_TRUE(t.numerical);
    EXPECT_EQ(t.message, "structure plugin 'beam' returned a value that is not finite: control_input(1, 0) = nan");
    p = synthetic_modal_plant(kX, true);
    p.omega.d[1][3] = std::numeric_limits<double>::infinity();
    t = thrown_by([&] { check_modal_plant("beam", p, 2, true); });
    EXPECT_TRUE(t.numerical);
    EXPECT_NE(t.message.find("domega/dx1[3] = inf"), std::string::npos) << t.message;
}

TEST(PluginContract, Evaluations) {
    EvaluationRequest with_gradient;
    EvaluationRequest value_only;
    value_only.gradient = false;
    Evaluation e;
    e.J = 2.5;
    e.gradient = Vec::Ones(2);
    EXPECT_NO_THROW(check_evaluation("ctl", e, 2, with_gradient));
    EXPECT_NO_THROW(check_evaluation("ctl", e, 2, value_only));

    e.gradient.resize(0);
    Thrown t = thrown_by([&] { check_evaluation("ctl", e, 2, with_gradient); });
    EXPECT_FALSE(t.numerical);
    EXPECT_NE(t.message.find("controller plugin 'ctl' broke the plugin contract (rule evaluate.gradient): the gradient "
                             "was requested and is empty; expected 2 entries"),
              std::string::npos)
        << t.message;
    EXPECT_NO_THROW(check_evaluation("ctl", e, 2, value_only));

    e.gradient = Vec::Ones(3);
    t = thrown_by([&] { check_evaluation("ctl", e, 2, value_only); });
    EXPECT_NE(t.message.find("the gradient has 3 entries, expected none (not requested) or 2"), std::string::npos)
        << t.message;

    e.gradient = Vec::Ones(2);
    e.gradient[1] = kNaN;
    t = thrown_by([&] { check_evaluation("ctl", e, 2, with_gradient); });
    EXPECT_TRUE(t.numerical);
    EXPECT_NE(t.message.find("dJ/dx1 = nan"), std::string::npos) << t.message;

    e.gradient = Vec::Ones(2);
    e.J = kNaN;
    t = thrown_by([&] { check_evaluation("ctl", e, 2, value_only); });
    EXPECT_TRUE(t.numerical);
    EXPECT_NE(t.message.find("controller plugin 'ctl' returned a value that is not finite: J = nan"), std::string::npos);
}

TEST(PluginContract, DesignSpace) {
    const flexloc::Bounds bounds{Vec::Zero(2), Vec::Ones(2)};
    EXPECT_EQ(check_design_space("beam", {"pair1.x", "pair2.x"}, bounds, kX), 2);
    Thrown t = thrown_by([&] { check_design_space("beam", {"pair1.x"}, bounds, kX.head(1)); });
    EXPECT_NE(t.message.find("(rule design_space): design_bounds() has 2 lower and 2 upper bounds for 1 design variables"),
              std::string::npos)
        << t.message;
    t = thrown_by([&] { check_design_space("beam", {"pair1.x", "pair2.x"}, bounds, Vec::Zero(3)); });
    EXPECT_NE(t.message.find("initial_design() has 3 entries for 2 design variables"), std::string::npos) << t.message;
    t = thrown_by([&] { check_design_space("beam", {"pair1.x", "pair2.x"}, {Vec::Ones(2), Vec::Zero(2)}, kX); });
    EXPECT_NE(t.message.find("design_bounds() of pair1.x are [1, 0]"), std::string::npos) << t.message;
    t = thrown_by([&] { check_design_space("beam", {}, {Vec(), Vec()}, Vec()); });
    EXPECT_NE(t.message.find("design_variables() is empty"), std::string::npos) << t.message;
}

TEST(PluginContract, GeneralizedPlantOfAWeighting) {
    using flexloc::GeneralizedPlant;
    using flexloc::engine::check_generalized_plant;
    const ModalPlant modal = synthetic_modal_plant(kX, true);
    const GeneralizedPlant good =
        flexloc::TransferFunctionWeighting(flexloc::test_support::synthetic_weights()).generalized_plant(modal);
    EXPECT_NO_THROW(check_generalized_plant("tf", good, modal, 2, true));
    auto expect_broken = [&](const std::function<void(GeneralizedPlant&)>& breaking, const std::string& rule,
                             const std::string& detail, bool numerical = false) {
        GeneralizedPlant g = good;
        breaking(g);
        const Thrown t = thrown_by([&] { check_generalized_plant("tf", g, modal, 2, true); });
        EXPECT_EQ(t.numerical, numerical) << t.message;
        if (!numerical) {
            EXPECT_NE(t.message.find("weighting plugin 'tf' broke the plugin contract (rule " + rule + ")"),
                      std::string::npos)
                << t.message;
        }
        EXPECT_NE(t.message.find(detail), std::string::npos) << t.message;
    };
    // w = [d; n] has n_d + n_y = 3 columns; a weighting that forgot the sensor noise has 1.
    expect_broken([](GeneralizedPlant& g) { g.B1.value = g.B1.value.leftCols(1).eval(); }, "generalized_plant.shape",
                  "B1 is");
    expect_broken([](GeneralizedPlant& g) { g.C2.d.pop_back(); }, "generalized_plant.derivatives", "C2 carries 1");
    expect_broken([](GeneralizedPlant& g) { g.physical_states = 4; }, "generalized_plant.physical_states",
                  "physical_states = 4 for 4 modes");
    expect_broken([](GeneralizedPlant& g) { g.blocks.pop_back(); }, "generalized_plant.blocks", "the blocks cover");
    expect_broken([](GeneralizedPlant& g) { g.blocks[1].offset = 3; }, "generalized_plant.blocks", "offset 3");
    expect_broken([](GeneralizedPlant& g) { g.z_labels.pop_back(); }, "generalized_plant.labels", "z_labels");
    expect_broken([](GeneralizedPlant& g) { g.A.d[1](0, 0) = kNaN; }, "", "dA/dx1(0, 0)", true);
}
