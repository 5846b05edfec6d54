// All four optimizers on one analytic surrogate of the Sec. 6.5 layout: plate 2.4 x 2.4, two
// 0.24 x 0.24 patches, a disturbance at (1.2, 1.2), the four Sec. 3.4 constraint sets. J pulls
// both patch corners to (0.5, 0.5); they start stacked in y (pair1 at (0.3, 0.3), pair2 at
// (0.3, 0.7)), so the y spacing constraint (gap 0.24/3) becomes active: by symmetry the optimum is
// x1 = x2 = 0.5, y1 = 0.5 - 0.16, y2 = 0.5 + 0.16, J* = 2 * 0.16^2.
#include "gradient_descent.hpp"
#include "ipopt_optimizer.hpp"
#include "mfd.hpp"
#include "nlopt_optimizer.hpp"
#include "engine/constraint_union.hpp"
#include "pzt_constraints.hpp"
#include "test_problems.hpp"
#include "test_setups.hpp"

#include <gtest/gtest.h>

#include <cstdio>

using flexloc::Vec;
using namespace flexloc::constraints;

namespace {

std::unique_ptr<flexloc::testing::AnalyticProblem> make_problem() {
    auto setup = flexloc::testing::plate_setup(2.4, 2.4, 2, 0.24, 0.24, {{1.2, 1.2}});
    const Layout layout = read_layout(setup, flexloc::constraints::LayoutOptions{}, true);
    auto p = std::make_unique<flexloc::testing::AnalyticProblem>(
        4, [](const Vec& x) { return (x.array() - 0.5).square().sum(); },
        [](const Vec& x) { return Vec(2 * (x.array() - 0.5)); });
    p->box.lower = Vec::Zero(4);
    p->box.upper = Vec::Constant(4, 2.4 - 0.24);
    p->extra = std::make_unique<flexloc::engine::ConstraintUnion>(std::vector<std::shared_ptr<const flexloc::ConstraintSet>>{
        std::make_shared<WithElementCounts<PatchBounds>>(layout, 0.01),
        std::make_shared<WithElementCounts<DisturbanceClearance>>(layout, 3.0, 3.0),
        std::make_shared<WithElementCounts<PatchSpacing>>(layout, 3.0, 3.0),
        std::make_shared<WithElementCounts<PatchOverlap>>(layout, 3.0, 3.0)});
    return p;
}

Vec start() {  // pair1 at (0.3, 0.3), pair2 stacked above it at (0.3, 0.7)
    Vec x(4);
    x << 0.3, 0.3, 0.3, 0.7;
    return x;
}

}  // namespace

// Runs every optimizer from x0 and checks feasibility, element counts and the known optimum.
void compare_all(const Vec& x0, const Vec& x_opt, double J_opt, bool with_mma) {

    std::vector<std::pair<std::string, std::unique_ptr<flexloc::Optimizer>>> runs;
    flexloc::optim::MfdOptions mfd;
    mfd.eps_z = 1e-6;
    runs.emplace_back("mfd", std::make_unique<flexloc::optim::Mfd>(mfd));
    runs.emplace_back("ipopt", std::make_unique<flexloc::optim::IpoptOptimizer>(flexloc::optim::IpoptOptions{}));
    for (const char* alg : {"LD_SLSQP", "LD_MMA", "LD_CCSAQ", "LN_COBYLA"}) {
        if (!with_mma && std::string(alg) == "LD_MMA") continue;
        flexloc::optim::NloptOptions o;
        o.algorithm = alg;
        o.max_evaluations = 5000;
        runs.emplace_back(std::string("nlopt:") + alg, std::make_unique<flexloc::optim::NloptOptimizer>(o));
    }
    for (auto& [name, optimizer] : runs) {
        auto p = make_problem();
        const auto counts0 = p->extra->element_counts(x0);
        const auto r = optimizer->minimize(*p, x0);
        std::printf("%-16s J = %.10f  f_evals %5d  wall %.3f s  %s\n", name.c_str(), r.J, r.f_evals, r.wall_s,
                    r.stop_reason.c_str());
        EXPECT_LE(p->extra->values(r.x).maxCoeff(), 1e-8) << name << ": " << r.stop_reason;
        EXPECT_EQ(p->extra->element_counts(r.x), counts0) << name;
        // 1 % of J* as in issue 5's comparison; the optimizers get much closer (1e-6).
        EXPECT_NEAR(r.J, J_opt, 0.01 * J_opt) << name << ": " << r.stop_reason;
        EXPECT_NEAR((r.x - x_opt).norm(), 0.0, 1e-3) << name << ": " << r.stop_reason;
    }
}

TEST(CompareOnPatches, StackedInYEveryOptimizerEndsFeasibleAtTheKnownOptimum) {
    // Optimum x1 = x2 = 0.5, y1 = 0.34, y2 = 0.66, J* = 2 * 0.16^2. The x projections overlap at
    // the start, so the smooth optimizers also keep the x offset (0) to keep element counts.
    // LD_MMA is left out here: with that offset pair (an equality as two inequalities) NLopt's
    // MMA takes ~3 minutes for ~1300 evaluations (it does reach J*); it runs in the next test.
    Vec x_opt(4);
    x_opt << 0.5, 0.34, 0.5, 0.66;
    compare_all(start(), x_opt, 2 * 0.16 * 0.16, false);
}

TEST(CompareOnPatches, SeparatedInBothDirectionsEveryOptimizerIncludingMma) {
    // pair2 starts up and right of pair1; both pulled to (0.5, 0.5): the spacing constraints in x
    // and y become active, optimum 0.34 / 0.66 in both coordinates, J* = 4 * 0.16^2.
    Vec x0(4), x_opt(4);
    x0 << 0.3, 0.3, 0.7, 0.7;
    x_opt << 0.34, 0.34, 0.66, 0.66;
    compare_all(x0, x_opt, 4 * 0.16 * 0.16, true);
}

TEST(CompareOnPatches, GradientDescentKeepsFeasibleButStallsOnTheConstraint) {
    // Documented behaviour: steepest descent only rejects infeasible trials, so it ends on the
    // spacing constraint, feasible, but not necessarily at the constrained optimum.
    auto p = make_problem();
    flexloc::optim::GradientDescentOptions o;
    o.max_iterations = 2000;
    const auto r = flexloc::optim::GradientDescent(o).minimize(*p, start());
    EXPECT_LE(p->extra->values(r.x).maxCoeff(), 0.0) << r.stop_reason;
    EXPECT_LT(r.J, (start().array() - 0.5).square().sum());
}
