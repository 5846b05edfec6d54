// Tests of the method of feasible directions: the direction LP on hand-solved problems, and the
// optimizer on problems with known optima.
#include "mfd.hpp"
#include "test_problems.hpp"

#include "engine/constraint_union.hpp"
#include "pzt_constraints.hpp"
#include "test_setups.hpp"

#include <gtest/gtest.h>

#include <cmath>

using flexloc::Mat;
using flexloc::Vec;
using flexloc::optim::Mfd;
using flexloc::optim::MfdOptions;
using flexloc::optim::solve_direction_lp;

namespace {
Vec vec2(double a, double b) {
    Vec v(2);
    v << a, b;
    return v;
}
}  // namespace

TEST(DirectionLp, HandSolvedTwoVariableProblem) {
    // grad f = (-1, -1), active constraint with gradient (1, 0), theta = 1. With unit gradients:
    // s1 + a <= 0, -(s1 + s2)/sqrt2 + a <= 0; best s2 = 1, then a = -s1 = (s1 + 1)/sqrt2, so
    // s1 = -1/(1 + sqrt2) = 1 - sqrt2 and alpha* = sqrt2 - 1.
    Mat G(1, 2);
    G << 1, 0;
    const auto lp = solve_direction_lp(vec2(-1, -1), G, Vec::Ones(1));
    EXPECT_NEAR(lp.alpha, std::sqrt(2.0) - 1.0, 1e-12);
    EXPECT_NEAR(lp.s[0], 1.0 - std::sqrt(2.0), 1e-12);
    EXPECT_NEAR(lp.s[1], 1.0, 1e-12);
}

TEST(DirectionLp, ZeroPushOffAllowsTangentDirection) {
    // theta = 0: the constraint row is only s1 <= 0 and the objective row a <= (s1 + s2)/sqrt2,
    // maximized by s1 = 0, s2 = 1: alpha* = 1/sqrt2 (a direction tangent to the constraint).
    Mat G(1, 2);
    G << 1, 0;
    const auto lp = solve_direction_lp(vec2(-1, -1), G, Vec::Zero(1));
    EXPECT_NEAR(lp.alpha, 1.0 / std::sqrt(2.0), 1e-12);
    EXPECT_NEAR(lp.s[0], 0.0, 1e-12);
    EXPECT_NEAR(lp.s[1], 1.0, 1e-12);
}

TEST(DirectionLp, KktPointGivesZeroAlpha) {
    // grad f = (-1, 0) pushes into the constraint with gradient (2, 0): no feasible descent.
    Mat G(1, 2);
    G << 2, 0;
    const auto lp = solve_direction_lp(vec2(-1, 0), G, Vec::Ones(1));
    EXPECT_NEAR(lp.alpha, 0.0, 1e-12);
}

TEST(DirectionLp, GradientScaleDoesNotChangeTheDirection) {
    Mat G(1, 2);
    G << 1, 0;
    const auto a = solve_direction_lp(vec2(-1, -1), G, Vec::Ones(1));
    const auto b = solve_direction_lp(vec2(-1e-6, -1e-6), 1e3 * G, Vec::Ones(1));
    EXPECT_NEAR(a.alpha, b.alpha, 1e-12);
    EXPECT_NEAR((a.s - b.s).norm(), 0.0, 1e-12);
}

TEST(Mfd, InteriorQuadraticBehavesLikeSteepestDescent) {
    const Vec c = vec2(0.3, -0.2);
    flexloc::testing::AnalyticProblem p(
        2, [&](const Vec& x) { return (x - c).squaredNorm(); }, [&](const Vec& x) { return Vec(2 * (x - c)); });
    p.box.lower = Vec::Constant(2, -1.0);
    p.box.upper = Vec::Constant(2, 1.0);
    MfdOptions o;
    o.eps2 = 1e-12;
    const auto r = Mfd(o).minimize(p, vec2(0.9, 0.8));
    EXPECT_TRUE(r.converged) << r.stop_reason;
    EXPECT_NEAR((r.x - c).norm(), 0.0, 1e-5) << r.stop_reason;
    EXPECT_EQ(r.f_evals, p.f_count);
    EXPECT_EQ(r.history.size(), static_cast<size_t>(r.iterations + 1));
}

TEST(Mfd, RosenbrockInUnitDisk) {
    // Optimum on the circle, ~(0.7864, 0.6177), f ~ 0.0457 (the classic fmincon example).
    auto p = flexloc::testing::make_rosenbrock_disk(1.0);
    const Vec opt = flexloc::testing::rosenbrock_disk_optimum(1.0);
    ASSERT_NEAR(opt[0], 0.7864, 1e-4);
    // The push-off keeps iterates about eps_z inside an active constraint, so the accuracy is set
    // by eps_z: with eps_z = 1e-7 the final point is measured ~3e-8 from the optimum; we allow 1e-6.
    MfdOptions o;
    o.max_iterations = 2000;
    o.eps_z = 1e-7;
    o.eps2 = 1e-12;
    o.eps3 = 1e-9;
    o.min_step = 1e-12;
    const auto r = Mfd(o).minimize(*p, vec2(-0.5, 0.5));
    EXPECT_TRUE(r.converged) << r.stop_reason;
    for (const auto& rec : r.history) EXPECT_LE(rec.x.squaredNorm(), 1.0) << "left the disk";
    EXPECT_NEAR((r.x - opt).norm(), 0.0, 1e-6) << r.stop_reason;
    EXPECT_NEAR(r.J, flexloc::testing::rosenbrock(opt), 1e-7) << r.stop_reason;
}

TEST(Mfd, RosenbrockInUnitDiskDefaultsAccuracyFollowsEpsZ) {
    // With the default eps_z = 1e-4 the iterate stops within a few eps_z of the optimum
    // (measured 1.5e-4 for eps_z = 1e-3, 3.4e-6 for 1e-5); we allow 10 eps_z.
    auto p = flexloc::testing::make_rosenbrock_disk(1.0);
    const Vec opt = flexloc::testing::rosenbrock_disk_optimum(1.0);
    const auto r = Mfd(MfdOptions{}).minimize(*p, vec2(-0.5, 0.5));
    EXPECT_NEAR((r.x - opt).norm(), 0.0, 1e-3) << r.stop_reason;
}

TEST(Mfd, Hs71TypeReachesKnownOptimum) {
    auto p = flexloc::testing::make_hs71();
    Vec x0(4);
    x0 << 1.0, 4.0, 4.0, 2.0;  // feasible: product 32 >= 25, sum of squares 37 <= 40
    MfdOptions o;
    o.max_iterations = 2000;
    const auto r = Mfd(o).minimize(*p, x0);
    EXPECT_NEAR(r.J, flexloc::testing::hs71_f_opt, 1e-3) << r.stop_reason;
    EXPECT_NEAR((r.x - flexloc::testing::hs71_x_opt()).norm(), 0.0, 1e-2) << r.stop_reason;
    for (const auto& rec : r.history) EXPECT_LE(p->constraints()->values(rec.x).maxCoeff(), 0.0);
}

TEST(Mfd, InfeasibleStartIsRefusedWithTheConstraintNamed) {
    auto p = flexloc::testing::make_rosenbrock_disk(1.0);
    try {
        Mfd(MfdOptions{}).minimize(*p, vec2(1.0, 1.0));
        FAIL() << "no error";
    } catch (const flexloc::Error& e) {
        EXPECT_NE(std::string(e.what()).find("x1^2 + x2^2 <= r^2"), std::string::npos) << e.what();
    }
}

TEST(Mfd, TwoBeamPatchesPulledTogetherStopAtTheSpacingConstraint) {
    // Beam L = 1, patches 0.1 long, both pulled to 0.5: the spacing constraint (gap 0.1/3) becomes
    // active with patch 1 first. Optimum: x2 = x1 + 0.1 + 0.1/3, x1 = 0.5 - (0.1 + 0.1/3)/2.
    auto setup = flexloc::testing::beam_setup(1.0, 2, 0.1, {});
    setup.parameters.set("position_reference", std::string("corner"));
    const auto own = flexloc::constraints::layout_options().read(setup.parameters);
    const auto layout = flexloc::constraints::read_layout(setup, own, true);
    flexloc::testing::AnalyticProblem p(
        2, [](const Vec& x) { return std::pow(x[0] - 0.5, 2) + std::pow(x[1] - 0.5, 2); },
        [](const Vec& x) { return vec2(2 * (x[0] - 0.5), 2 * (x[1] - 0.5)); });
    p.box.lower = Vec::Zero(2);
    p.box.upper = Vec::Constant(2, 0.9);
    // Spacing and overlap together, as a config would give them: with spacing alone a long step
    // can jump over the forbidden band straight onto the other patch (an aligned, element-count
    // preserving overlap) where the spacing row is off; the overlap row forbids that.
    using namespace flexloc::constraints;
    p.extra = std::make_unique<flexloc::engine::ConstraintUnion>(std::vector<std::shared_ptr<const flexloc::ConstraintSet>>{
        std::make_shared<WithElementCounts<PatchSpacing>>(layout, 3.0, 3.0),
        std::make_shared<WithElementCounts<PatchOverlap>>(layout, 3.0, 3.0)});
    MfdOptions o;
    o.eps_z = 1e-6;
    o.eps2 = 1e-12;
    o.eps3 = 1e-9;
    o.min_step = 1e-12;
    const auto r = Mfd(o).minimize(p, vec2(0.2, 0.7));
    const double gap = 0.1 + 0.1 / 3;
    EXPECT_TRUE(r.converged) << r.stop_reason;
    EXPECT_NEAR(r.x[0], 0.5 - gap / 2, 1e-5) << r.stop_reason;
    EXPECT_NEAR(r.x[1], 0.5 + gap / 2, 1e-5) << r.stop_reason;
    for (const auto& rec : r.history) EXPECT_LE(rec.x[0] + gap, rec.x[1] + 1e-15);
    EXPECT_EQ(p.extra->element_counts(r.x), p.extra->element_counts(vec2(0.2, 0.7)));
}

TEST(Mfd, AlignedStepKeepsTheElementCountAndReachesTheOptimum) {
    // Beam L = 1, one patch of 0.1 with 2 elements (mid node at x1 + 0.05), a disturbance line
    // at 0.35, J = (x1 - 0.3)^2. The patch may contain 0.35 only on its mid node, x1 = 0.3: the
    // optimum. From 0.12 the steps go 0.22, then t = 0.1 (to 0.32) would cut the patch off its
    // node; the aligned step t = 0.08 (Fig. 3.7 (b)) lands exactly on x1 = 0.3.
    auto setup = flexloc::testing::beam_setup(1.0, 1, 0.1, {0.35});
    const auto layout = flexloc::constraints::read_layout(setup, flexloc::constraints::LayoutOptions{}, true);
    flexloc::testing::AnalyticProblem p(
        1, [](const Vec& x) { return std::pow(x[0] - 0.3, 2); }, [](const Vec& x) { return Vec(2 * (x.array() - 0.3)); });
    p.box.lower = Vec::Zero(1);
    p.box.upper = Vec::Constant(1, 0.9);
    p.extra = std::make_unique<flexloc::constraints::WithElementCounts<flexloc::constraints::PatchBounds>>(layout, 0.01);
    Vec x0(1);
    x0 << 0.12;
    MfdOptions o;
    o.initial_step = 0.1 / 0.9;  // t0 = 0.1 with the bound scale 0.9
    const auto r = Mfd(o).minimize(p, x0);
    EXPECT_NEAR(r.x[0], 0.3, 1e-12) << r.stop_reason;
    EXPECT_EQ(p.extra->element_counts(r.x), p.extra->element_counts(x0));
    for (const auto& rec : r.history) EXPECT_EQ(p.extra->element_counts(rec.x), p.extra->element_counts(x0));
}

TEST(AlignedSteps, BeamPatchMeetingADisturbanceLine) {
    auto setup = flexloc::testing::beam_setup(1.0, 1, 0.1, {0.35});
    const auto layout = flexloc::constraints::read_layout(setup, flexloc::constraints::LayoutOptions{}, true);
    Vec x(1), s(1);
    x << 0.22;
    s << 1.0;
    // Right edge, mid node, left edge of [0.22, 0.32] reach 0.35 at t = 0.03, 0.08, 0.13.
    const auto t = flexloc::constraints::aligned_steps(layout, x, s, 1.0);
    ASSERT_EQ(t.size(), 3u);
    EXPECT_NEAR(t[0], 0.03, 1e-14);
    EXPECT_NEAR(t[1], 0.08, 1e-14);
    EXPECT_NEAR(t[2], 0.13, 1e-14);
}
