// Def. 3.4.4 on hand-computed layouts: patches 0.24 x 0.24, n = 3 (gap l/n = 0.08).
#include "factory.hpp"
#include "engine/constraint_union.hpp"
#include "pzt_constraints.hpp"
#include "test_setups.hpp"

#include <gtest/gtest.h>

using flexloc::Vec;

namespace {
std::unique_ptr<flexloc::ConstraintSet> make(flexloc::ConstraintSetup s) {
    return flexloc::constraints::make_patch_overlap(s);
}
Vec v4(double a, double b, double c, double d) {
    Vec v(4);
    v << a, b, c, d;
    return v;
}
}  // namespace

TEST(PatchOverlap, SeparatedInXSecondRight) {
    auto set = make(flexloc::testing::plate_setup(2.4, 2.4, 2, 0.24, 0.24, {}));
    ASSERT_EQ(set->size(), 1);
    const Vec x = v4(0.3, 0.3, 0.7, 0.4);
    // Candidates: 0.3+0.32-0.7 = -0.08 (3.41), 0.7+0.32-0.3 (3.42), 0.3+0.32-0.4 (3.43), 0.4+0.32-0.3 (3.44)
    EXPECT_NEAR(set->values(x)[0], -0.08, 1e-14);
    EXPECT_EQ(set->jacobian(x).row(0), v4(1, 0, -1, 0).transpose());
}

TEST(PatchOverlap, SeparatedInYFirstAbove) {
    auto set = make(flexloc::testing::plate_setup(2.4, 2.4, 2, 0.24, 0.24, {}));
    const Vec x = v4(0.3, 0.7, 0.35, 0.3);
    EXPECT_NEAR(set->values(x)[0], 0.3 + 0.32 - 0.7, 1e-14);  // (3.44): c2y + 2b + 2b/n - c1y
    EXPECT_EQ(set->jacobian(x).row(0), v4(0, -1, 0, 1).transpose());
}

TEST(PatchOverlap, OverlapIsViolated) {
    auto set = make(flexloc::testing::plate_setup(2.4, 2.4, 2, 0.24, 0.24, {}));
    EXPECT_NEAR(set->values(v4(0.3, 0.3, 0.4, 0.45))[0], 0.3 + 0.32 - 0.45, 1e-14);  // best candidate still > 0
    EXPECT_GT(set->values(v4(0.3, 0.3, 0.4, 0.45))[0], 0.0);
}

TEST(PatchOverlap, FixedBranchKeepsTheStartSeparation) {
    auto set = make(flexloc::testing::plate_setup(2.4, 2.4, 2, 0.24, 0.24, {}));
    const Vec start = v4(0.3, 0.3, 0.7, 0.4);
    const Vec moved = v4(0.3, 0.3, 0.3, 0.9);  // now separated in y instead
    EXPECT_NEAR(set->values_on_branch(moved, start)[0], 0.32, 1e-14);  // (3.41) kept: violated
    EXPECT_NEAR(set->values(moved)[0], 0.3 + 0.32 - 0.9, 1e-14);      // re-chosen: (3.43) holds
}

TEST(PatchOverlap, BeamBothOrders) {
    auto set = make(flexloc::testing::beam_setup(1.0, 2, 0.1, {}));
    Vec a(2), b(2);
    a << 0.2, 0.5;
    b << 0.5, 0.2;
    const double h = 0.1 / 3;
    EXPECT_NEAR(set->values(a)[0], 0.2 + 0.1 + h - 0.5, 1e-14);
    EXPECT_EQ(set->jacobian(a).row(0), Eigen::RowVector2d(1, -1));
    EXPECT_NEAR(set->values(b)[0], 0.2 + 0.1 + h - 0.5, 1e-14);
    EXPECT_EQ(set->jacobian(b).row(0), Eigen::RowVector2d(-1, 1));
}

TEST(ConstraintUnion, StacksRowsAndForwardsBranches) {
    using namespace flexloc::constraints;
    auto s = flexloc::testing::plate_setup(2.4, 2.4, 2, 0.24, 0.24, {});
    const Layout layout = read_layout(s, LayoutOptions{}, true);
    flexloc::engine::ConstraintUnion both({std::make_shared<WithElementCounts<PatchSpacing>>(layout, 3.0, 3.0),
                          std::make_shared<WithElementCounts<PatchOverlap>>(layout, 3.0, 3.0)});
    ASSERT_EQ(both.size(), 7);
    EXPECT_EQ(both.names()[6], "no overlap(pair1, pair2)");
    const Vec start = v4(0.3, 0.3, 0.7, 0.4);
    const Vec moved = v4(0.3, 0.3, 0.3, 0.9);
    const Vec g = both.values_on_branch(moved, start);
    EXPECT_NEAR(g[0], 0.32, 1e-14);  // spacing (3.37) kept from the start
    EXPECT_NEAR(g[6], 0.32, 1e-14);  // overlap (3.41) kept from the start
    EXPECT_EQ(both.jacobian(start).row(6), v4(1, 0, -1, 0).transpose());
    EXPECT_EQ(both.element_counts(start).size(), 8u);
    EXPECT_NE(both.describe_branches(start).find("(3.37)"), std::string::npos);
}
