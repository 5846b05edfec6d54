// Tests of the gradient_descent optimizer on analytic problems with known minima.
#include "gradient_descent.hpp"
#include "test_problems.hpp"

#include "flexloc/errors.hpp"

#include <gtest/gtest.h>

#include <cmath>

using flexloc::Mat;
using flexloc::NumericalError;
using flexloc::OptimizationResult;
using flexloc::Vec;
using flexloc::optim::GradientDescent;
using flexloc::optim::GradientDescentOptions;
using flexloc::testing::AnalyticProblem;

namespace {

Vec vec2(double a, double b) {
    Vec v(2);
    v << a, b;
    return v;
}

// History and counters must tell the same story as the result.
void expect_consistent_history(const AnalyticProblem& p, const OptimizationResult& r, const Vec& x0) {
    ASSERT_EQ(r.history.size(), static_cast<size_t>(r.iterations + 1));  // start point + accepted iterates
    ASSERT_EQ(p.reported.size(), r.history.size());
    EXPECT_EQ(r.history.front().x, x0);
    EXPECT_EQ(r.history.front().iteration, 0);
    EXPECT_EQ(r.history.back().x, r.x);
    EXPECT_DOUBLE_EQ(r.history.back().J, r.J);
    EXPECT_EQ(r.f_evals, p.f_count);
    EXPECT_EQ(r.g_evals, p.g_count);
    EXPECT_GE(r.wall_s, 0.0);
    EXPECT_FALSE(r.stop_reason.empty());
    for (size_t k = 1; k < r.history.size(); ++k) {
        const auto& prev = r.history[k - 1];
        const auto& rec = r.history[k];
        EXPECT_EQ(rec.iteration, static_cast<int>(k));
        EXPECT_LT(rec.J, prev.J) << "iteration " << k << " did not decrease J";
        EXPECT_NEAR(rec.step, (rec.x - prev.x).norm(), 1e-14);
        EXPECT_GE(rec.f_evals, prev.f_evals + 1);
        EXPECT_GE(rec.g_evals, prev.g_evals + 1);  // one gradient per accepted point
        EXPECT_EQ(rec.x, p.reported[k].x);
    }
}

}  // namespace

TEST(GradientDescent, QuadraticReachesMinimum) {
    // f = 0.5 (x-c)' H (x-c), H = diag(1, 10). With the step tolerance eps = 1e-6 * 2 (bounds
    // [-1,1]) the backtracking accepts t >= beta * 2 (1 - alpha) ||g|| / lambda_max, so at the stop
    // ||g|| <= lambda_max eps / (2 (1 - alpha) beta) = 2.9e-5 and ||x - c|| <= ||g|| / lambda_min.
    const Vec c = vec2(0.3, -0.2);
    const Vec h = vec2(1.0, 10.0);
    AnalyticProblem p(
        2, [&](const Vec& x) { return 0.5 * (x - c).dot(h.cwiseProduct(x - c)); },
        [&](const Vec& x) { return Vec(h.cwiseProduct(x - c)); });
    p.box.lower = Vec::Constant(2, -1.0);
    p.box.upper = Vec::Constant(2, 1.0);
    const Vec x0 = vec2(0.9, 0.8);
    GradientDescentOptions o;
    o.max_iterations = 5000;
    const auto r = GradientDescent(o).minimize(p, x0);
    EXPECT_TRUE(r.converged) << r.stop_reason;
    EXPECT_NEAR((r.x - c).norm(), 0.0, 3e-5) << r.stop_reason;
    EXPECT_LT(r.J, 1e-8);
    EXPECT_NE(r.stop_reason.find("step length"), std::string::npos) << r.stop_reason;
    expect_consistent_history(p, r, x0);
}

TEST(GradientDescent, RosenbrockReachesMinimum) {
    // Steepest descent zig-zags along the valley (condition number ~2500 at the minimum), hence
    // the large iteration budget. Same bound as above with lambda_max ~ 1002, lambda_min ~ 0.4 and
    // eps = 1e-9 * 4: ||x - x*|| <= 1002 eps / (0.7 * 0.4) ~ 1.4e-5; we test 1e-4.
    AnalyticProblem p(2, flexloc::testing::rosenbrock, flexloc::testing::rosenbrock_gradient);
    p.box.lower = Vec::Constant(2, -2.0);
    p.box.upper = Vec::Constant(2, 2.0);
    const Vec x0 = vec2(-1.2, 1.0);
    GradientDescentOptions o;
    o.max_iterations = 200000;
    o.step_tolerance = 1e-9;
    o.min_step = 1e-14;
    const auto r = GradientDescent(o).minimize(p, x0);
    EXPECT_TRUE(r.converged) << r.stop_reason;
    EXPECT_NEAR(r.x[0], 1.0, 1e-4) << r.stop_reason;
    EXPECT_NEAR(r.x[1], 1.0, 2e-4) << r.stop_reason;
    expect_consistent_history(p, r, x0);
}

TEST(GradientDescent, MinimumOnUpperBoundSlidesAlongIt) {
    // f = (x1 - 2)^2 + (x2 - 0.4)^2 + 0.5 (x1 - x2)^2 on [0,1]^2: the unconstrained minimum is
    // outside; with x1 = 1 active, df/dx2 = 0 gives x2 = 0.6 and df/dx1 = -1.6 < 0 (KKT holds).
    AnalyticProblem p(
        2,
        [](const Vec& x) {
            return std::pow(x[0] - 2, 2) + std::pow(x[1] - 0.4, 2) + 0.5 * std::pow(x[0] - x[1], 2);
        },
        [](const Vec& x) {
            return vec2(2 * (x[0] - 2) + (x[0] - x[1]), 2 * (x[1] - 0.4) - (x[0] - x[1]));
        });
    p.box.lower = Vec::Constant(2, 0.0);
    p.box.upper = Vec::Constant(2, 1.0);
    const Vec x0 = vec2(0.2, 0.9);
    const auto r = GradientDescent(GradientDescentOptions{}).minimize(p, x0);
    EXPECT_TRUE(r.converged) << r.stop_reason;
    EXPECT_EQ(r.x[0], 1.0);  // exactly on the bound, never beyond
    // Along the bound f is 1-D quadratic with curvature 3: ||g_2|| <= 3 eps / 0.7 -> |dx2| < 1e-5.
    EXPECT_NEAR(r.x[1], 0.6, 1e-5) << r.stop_reason;
    for (const auto& rec : r.history) {
        EXPECT_LE(rec.x.maxCoeff(), 1.0);
        EXPECT_GE(rec.x.minCoeff(), 0.0);
    }
    expect_consistent_history(p, r, x0);
}

TEST(GradientDescent, MinimumInCornerStopsOnZeroProjectedGradient) {
    AnalyticProblem p(
        2, [](const Vec& x) { return std::pow(x[0] - 2, 2) + std::pow(x[1] + 1, 2); },
        [](const Vec& x) { return vec2(2 * (x[0] - 2), 2 * (x[1] + 1)); });
    p.box.lower = Vec::Constant(2, 0.0);
    p.box.upper = Vec::Constant(2, 1.0);
    const Vec x0 = vec2(0.5, 0.5);
    const auto r = GradientDescent(GradientDescentOptions{}).minimize(p, x0);
    EXPECT_TRUE(r.converged);
    // The corner is reached exactly or within min_step (1e-12) of it.
    EXPECT_NEAR((r.x - vec2(1.0, 0.0)).norm(), 0.0, 1e-12);
    EXPECT_NE(r.stop_reason.find("projected gradient is zero"), std::string::npos) << r.stop_reason;
    expect_consistent_history(p, r, x0);
}

TEST(GradientDescent, RejectsTrialPointsThatCannotBeEvaluated) {
    // Minimum at (0.5, 0.5); J cannot be evaluated for x1 > 0.7 (like an unstable closed loop).
    // With t0 = 1 the first trial from (0, 0.3) lands at x1 = 0.93 and must be rejected.
    int refused = 0;
    AnalyticProblem p(
        2,
        [&](const Vec& x) {
            if (x[0] > 0.7) {
                ++refused;
                throw NumericalError("closed_loop_unstable", "test: unstable for x1 > 0.7");
            }
            return std::pow(x[0] - 0.5, 2) + std::pow(x[1] - 0.5, 2);
        },
        [](const Vec& x) { return vec2(2 * (x[0] - 0.5), 2 * (x[1] - 0.5)); });
    p.box.lower = Vec::Constant(2, 0.0);
    p.box.upper = Vec::Constant(2, 1.0);
    GradientDescentOptions o;
    o.initial_step = 1.0;
    const Vec x0 = vec2(0.0, 0.3);
    const auto r = GradientDescent(o).minimize(p, x0);
    EXPECT_GT(refused, 0);
    EXPECT_TRUE(r.converged) << r.stop_reason;
    EXPECT_NEAR((r.x - vec2(0.5, 0.5)).norm(), 0.0, 1e-5);
    for (const auto& rec : r.history) EXPECT_LE(rec.x[0], 0.7);
    expect_consistent_history(p, r, x0);
}

TEST(GradientDescent, MinimumBeyondTheEvaluableRegionEndsAtItsEdge) {
    // The true minimum (0.8, 0.5) cannot be evaluated (x1 > 0.6 throws): the iterates approach
    // x1 = 0.6 and the line search ends on rejections, which is not reported as convergence.
    AnalyticProblem p(
        2,
        [](const Vec& x) {
            if (x[0] > 0.6) throw NumericalError("closed_loop_unstable", "test: unstable for x1 > 0.6");
            return std::pow(x[0] - 0.8, 2) + std::pow(x[1] - 0.5, 2);
        },
        [](const Vec& x) { return vec2(2 * (x[0] - 0.8), 2 * (x[1] - 0.5)); });
    p.box.lower = Vec::Constant(2, 0.0);
    p.box.upper = Vec::Constant(2, 1.0);
    const Vec x0 = vec2(0.1, 0.1);
    GradientDescentOptions o;
    o.max_iterations = 10000;
    const auto r = GradientDescent(o).minimize(p, x0);
    EXPECT_LE(r.x[0], 0.6);
    EXPECT_GT(r.x[0], 0.6 - 1e-4);
    EXPECT_FALSE(r.converged) << r.stop_reason;
    EXPECT_NE(r.stop_reason.find("cannot evaluate"), std::string::npos) << r.stop_reason;
    expect_consistent_history(p, r, x0);
}

TEST(GradientDescent, NumericalErrorAtStartPointPropagates) {
    AnalyticProblem p(
        1, [](const Vec&) -> double { throw NumericalError("closed_loop_unstable", "unstable at start"); },
        [](const Vec& x) { return x; });
    EXPECT_THROW(GradientDescent(GradientDescentOptions{}).minimize(p, Vec::Zero(1)), NumericalError);
}

TEST(GradientDescent, StartOutsideBoundsIsRefusedWithTheVariableNamed) {
    AnalyticProblem p(2, [](const Vec& x) { return x.squaredNorm(); }, [](const Vec& x) { return Vec(2 * x); });
    p.box.lower = Vec::Constant(2, 0.0);
    p.box.upper = Vec::Constant(2, 1.0);
    try {
        GradientDescent(GradientDescentOptions{}).minimize(p, vec2(0.5, 1.5));
        FAIL() << "no error";
    } catch (const flexloc::Error& e) {
        EXPECT_NE(std::string(e.what()).find("x2 = 1.5"), std::string::npos) << e.what();
    }
}

TEST(GradientDescent, MaxIterationsStopIsNotConvergence) {
    AnalyticProblem p(2, flexloc::testing::rosenbrock, flexloc::testing::rosenbrock_gradient);
    GradientDescentOptions o;
    o.max_iterations = 5;
    const auto r = GradientDescent(o).minimize(p, vec2(-1.2, 1.0));
    EXPECT_FALSE(r.converged);
    EXPECT_EQ(r.iterations, 5);
    EXPECT_NE(r.stop_reason.find("max_iterations = 5"), std::string::npos) << r.stop_reason;
    expect_consistent_history(p, r, vec2(-1.2, 1.0));
}

TEST(GradientDescent, KeepsGeneralConstraintsByRejectingTrials) {
    auto p = flexloc::testing::make_rosenbrock_disk(1.5);
    const Vec x0 = vec2(-1.0, 0.0);
    GradientDescentOptions o;
    o.max_iterations = 2000;
    const auto r = GradientDescent(o).minimize(*p, x0);
    for (const auto& rec : r.history) EXPECT_LE(rec.x.squaredNorm(), 1.5);
    EXPECT_LT(r.J, flexloc::testing::rosenbrock(x0));
}

TEST(GradientDescent, ParametersDeclaredWithDefaults) {
    const auto options = flexloc::optim::gradient_descent_options();
    const auto specs = options.specs();
    flexloc::ParameterSet set("optimizer", {});
    std::vector<std::string> names;
    for (const auto& s : specs) {
        names.push_back(s.name);
        EXPECT_FALSE(s.description.empty());
        EXPECT_FALSE(s.required());
        set.set(s.name, s.default_value);
    }
    // No `seed`: the method is deterministic, so a config giving one is an unknown key.
    EXPECT_EQ(names, (std::vector<std::string>{"alpha_hat", "beta_hat", "initial_step", "max_iterations",
                                               "step_tolerance", "min_step"}));
    // alpha_hat in (0, 0.5) and beta_hat in (0, 1): open at both ends, checked by the host.
    for (const auto& s : specs)
        if (s.name == "alpha_hat" || s.name == "beta_hat") {
            EXPECT_TRUE(s.min_exclusive && s.max_exclusive) << s.name;
        }
    const auto o = options.read(set);
    EXPECT_EQ(o.alpha_hat, 0.3);
    EXPECT_EQ(o.beta_hat, 0.5);
    EXPECT_EQ(o.initial_step, 0.1);
    EXPECT_EQ(o.step_tolerance, 1e-6);
    EXPECT_EQ(o.max_iterations, 200);
    set.set("min_step", 0.1, flexloc::SourceLocation{"case.toml", 7, 1});
    try {
        (void)options.read(set);
        ADD_FAILURE() << "min_step = initial_step accepted";
    } catch (const flexloc::ConfigError& e) {
        EXPECT_EQ(e.key(), "optimizer.min_step");
        EXPECT_EQ(e.where().line, 7);
    }
}
