#include "beam_modal.hpp"

#include "flexloc/errors.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

using namespace flexloc;
using namespace flexloc::beam_modal;

namespace {
BeamSpec thesis_beam() {
    BeamSpec s;
    s.pairs = {0.25, 0.65};
    s.disturbances = {0.35};
    return s;
}
}  // namespace

TEST(BeamModal, FrequenciesAreAnalytic) {
    BeamSpec s = thesis_beam();
    s.length = 2.0;
    s.EI = 3.0;
    s.rhoA = 0.5;
    const ModalPlant p = BeamModal(s).modal_plant((Vec(2) << 0.5, 1.3).finished(), false);
    for (int i = 1; i <= s.modes; ++i)
        EXPECT_NEAR(p.omega.value[i - 1], std::pow(i * std::numbers::pi, 2) * std::sqrt(3.0 / (0.5 * 16.0)), 1e-12);
}

TEST(BeamModal, ModesAreMassNormalized) {
    BeamSpec s = thesis_beam();
    s.length = 1.7;
    s.rhoA = 2.5;
    const BeamModal beam(s);
    // Midpoint rule on a smooth periodic integrand is accurate far beyond 1e-10 here.
    const int n = 4000;
    for (int i = 1; i <= 4; ++i)
        for (int j = 1; j <= 4; ++j) {
            double m = 0;
            for (int k = 0; k < n; ++k) {
                const double xi = (k + 0.5) * s.length / n;
                m += s.rhoA * beam.mode_shape(i, xi) * beam.mode_shape(j, xi) * s.length / n;
            }
            EXPECT_NEAR(m, i == j ? 1.0 : 0.0, 1e-10);
        }
}

TEST(BeamModal, ParticipationsAndOutputs) {
    const BeamModal beam(thesis_beam());
    const ModalPlant p = beam.modal_plant((Vec(2) << 0.25, 0.65).finished(), false);
    EXPECT_NEAR(p.control_input.value(0, 0), std::sqrt(2.0) * std::sin(0.25 * std::numbers::pi), 1e-14);
    EXPECT_NEAR(p.disturbance_input.value(1, 0), std::sqrt(2.0) * std::sin(0.7 * std::numbers::pi), 1e-14);
    EXPECT_EQ(p.error_output.value.rows(), 3);  // w(pair1), w(pair2), w(d1)
    EXPECT_EQ((p.sensor_output.value - p.control_input.value.transpose()).norm(), 0.0);
    EXPECT_EQ((p.error_output.value.row(2) - p.disturbance_input.value.col(0).transpose()).norm(), 0.0);
}

TEST(BeamModal, DerivativesMatchFiniteDifferences) {
    const BeamModal beam(thesis_beam());
    for (const Vec& x : {Vec((Vec(2) << 0.25, 0.65).finished()), Vec((Vec(2) << 0.41, 0.13).finished())}) {
        const ModalPlant p = beam.modal_plant(x, true);
        for (int k = 0; k < 2; ++k) {
            const double h = 1e-6;
            Vec xp = x, xm = x;
            xp[k] += h;
            xm[k] -= h;
            const ModalPlant pp = beam.modal_plant(xp, false), pm = beam.modal_plant(xm, false);
            const Mat fd_u = (pp.control_input.value - pm.control_input.value) / (2 * h);
            const Mat fd_e = (pp.error_output.value - pm.error_output.value) / (2 * h);
            EXPECT_LT((fd_u - p.control_input.d[k]).norm(), 1e-7 * fd_u.norm());
            EXPECT_LT((fd_e - p.error_output.d[k]).norm(), 1e-7 * fd_e.norm());
            EXPECT_EQ(p.omega.d[k].norm(), 0.0);
        }
    }
}

TEST(BeamModal, RefusesPairOutsideTheBeam) {
    StructureSetup setup;
    setup.structure = ParameterSet("structure", {"beam.toml", 1});
    setup.structure.set("length", 1.0);
    setup.structure.set("EI", 1.0);
    setup.structure.set("rhoA", 1.0);
    setup.structure.set("modes", 10LL);
    setup.structure.set("damping", 0.001);
    setup.structure.set("edge_margin", 0.0);  // fraction of L
    ParameterSet pair("actuator[2]", {"beam.toml", 12});
    pair.set("position", 1.4, SourceLocation{"beam.toml", 13});
    ParameterSet ok("actuator[1]", {"beam.toml", 9});
    ok.set("position", 0.3, SourceLocation{"beam.toml", 10});
    ParameterSet dist("disturbance[1]", {"beam.toml", 15});
    dist.set("position", 0.35, SourceLocation{"beam.toml", 16});
    setup.pairs = {ok, pair};
    setup.disturbances = {dist};
    try {
        spec_from_setup(setup);
        FAIL() << "expected a ConfigError";
    } catch (const ConfigError& e) {
        EXPECT_EQ(e.where().line, 13);
        EXPECT_NE(std::string(e.what()).find("actuator[2].position"), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("outside"), std::string::npos) << e.what();
    }
    setup.pairs = {ok};
    EXPECT_EQ(spec_from_setup(setup).pairs.size(), 1u);
    EXPECT_THROW(BeamModal(spec_from_setup(setup)).modal_plant(Vec::Constant(1, -0.1), false), Error);
}
