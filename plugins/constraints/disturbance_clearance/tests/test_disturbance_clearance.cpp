// Def. 3.4.2 on hand-computed layouts: plate 2.4 x 2.4, patch 0.24 x 0.24, p = 3 (l/p = 0.08),
// disturbance at (1.2, 1.2) as in Sec. 6.4.
#include "factory.hpp"
#include "test_setups.hpp"

#include <gtest/gtest.h>

using flexloc::Mat;
using flexloc::Vec;

namespace {
std::unique_ptr<flexloc::ConstraintSet> make() {
    auto s = flexloc::testing::plate_setup(2.4, 2.4, 1, 0.24, 0.24, {{1.2, 1.2}});
    return flexloc::constraints::make_disturbance_clearance(s);
}
Vec xy(double x, double y) {
    Vec v(2);
    v << x, y;
    return v;
}
}  // namespace

TEST(DisturbanceClearance, PatchBeforeDisturbanceInXAndAroundItInY) {
    auto set = make();
    ASSERT_EQ(set->size(), 4);  // 1 patch x 1 disturbance x 2 directions x 2 rows
    const Vec x = xy(0.6, 1.1);
    const Vec g = set->values(x);
    const Mat J = set->jacobian(x);
    // x: d = 1.2 after the patch [0.6, 0.84]: c + l + l/p - d (3.35)
    EXPECT_NEAR(g[0], 0.6 + 0.24 + 0.08 - 1.2, 1e-14);
    EXPECT_EQ(J.row(0), xy(1, 0).transpose());
    EXPECT_EQ(g[1], -2.4);  // second row unused in this branch
    EXPECT_EQ(J.row(1), xy(0, 0).transpose());
    // y: d = 1.2 on the patch [1.1, 1.34]: c - d + l/p (3.33) and d - c - l + l/p (corrected 3.34)
    EXPECT_NEAR(g[2], 1.1 - 1.2 + 0.08, 1e-14);
    EXPECT_EQ(J.row(2), xy(0, 1).transpose());
    EXPECT_NEAR(g[3], 1.2 - 1.1 - 0.24 + 0.08, 1e-14);
    EXPECT_EQ(J.row(3), xy(0, -1).transpose());
    EXPECT_TRUE((g.array() <= 0).all());
}

TEST(DisturbanceClearance, PatchAfterDisturbance) {
    auto set = make();
    const Vec x = xy(1.3, 1.5);
    const Vec g = set->values(x);
    const Mat J = set->jacobian(x);
    EXPECT_NEAR(g[0], 1.2 - 1.3 + 0.08, 1e-14);  // d - c + l/p (3.36)
    EXPECT_EQ(J.row(0), xy(-1, 0).transpose());
    EXPECT_NEAR(g[2], 1.2 - 1.5 + 0.08, 1e-14);
    EXPECT_EQ(J.row(2), xy(0, -1).transpose());
}

TEST(DisturbanceClearance, TooCloseToAnEdgeIsViolated) {
    auto set = make();
    // Left edge 0.05 left of d (< l/p = 0.08): on-patch branch, first row violated by 0.03.
    EXPECT_NEAR(set->values(xy(1.15, 0.3))[0], 0.03, 1e-14);
    // Patch starts 0.05 right of d: before-branch violated by 0.03.
    EXPECT_NEAR(set->values(xy(1.25, 0.3))[0], 0.03, 1e-14);
    // d 0.05 left of the right edge: corrected (3.34) violated by 0.03.
    EXPECT_NEAR(set->values(xy(1.2 - 0.19, 0.3))[1], 0.03, 1e-14);
}

TEST(DisturbanceClearance, BranchFixedAtTheBranchPoint) {
    auto set = make();
    const Vec start = xy(0.6, 0.3);  // patch before d in both directions
    const Vec later = xy(1.3, 0.3);  // would be "after d" if re-evaluated
    const Vec fixed = set->values_on_branch(later, start);
    EXPECT_NEAR(fixed[0], 1.3 + 0.24 + 0.08 - 1.2, 1e-14);  // (3.35) still imposed: violated
    EXPECT_NEAR(set->values(later)[0], 1.2 - 1.3 + 0.08, 1e-14);
    EXPECT_NE(set->describe_branches(start).find("(3.35)"), std::string::npos);
}

TEST(DisturbanceClearance, BeamTwoDisturbancesTwoPatches) {
    auto s = flexloc::testing::beam_setup(1.0, 2, 0.1, {0.35, 0.45});
    auto set = flexloc::constraints::make_disturbance_clearance(s);
    ASSERT_EQ(set->size(), 8);
    Vec x(2);
    x << 0.2, 0.5;
    const Vec g = set->values(x);
    const double h = 0.1 / 3;
    EXPECT_NEAR(g[0], 0.2 + 0.1 + h - 0.35, 1e-14);  // pair1, d1 after the patch
    EXPECT_NEAR(g[2], 0.2 + 0.1 + h - 0.45, 1e-14);  // pair1, d2 after the patch
    EXPECT_NEAR(g[4], 0.35 - 0.5 + h, 1e-14);        // pair2, d1 before the patch
    EXPECT_NEAR(g[6], 0.45 - 0.5 + h, 1e-14);        // pair2, d2 before the patch
    EXPECT_EQ(set->jacobian(x)(6, 1), -1.0);
}
