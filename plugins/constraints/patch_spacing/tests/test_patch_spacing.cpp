// Def. 3.4.3 on hand-computed layouts: patches 0.24 x 0.24, p = 3 (gap l/p = 0.08).
#include "factory.hpp"
#include "test_setups.hpp"

#include <gtest/gtest.h>

using flexloc::Mat;
using flexloc::Vec;

namespace {
std::unique_ptr<flexloc::ConstraintSet> make(flexloc::ConstraintSetup s) {
    return flexloc::constraints::make_patch_spacing(s);
}
Vec v4(double a, double b, double c, double d) {
    Vec v(4);
    v << a, b, c, d;
    return v;
}
}  // namespace

TEST(PatchSpacing, FirstPatchFirstInXOverlappingInY) {
    auto set = make(flexloc::testing::plate_setup(2.4, 2.4, 2, 0.24, 0.24, {}));
    ASSERT_EQ(set->size(), 6);  // per direction: spacing, offset kept +, offset kept -
    const Vec x = v4(0.3, 0.3, 0.7, 0.4);
    const Vec g = set->values(x);
    const Mat J = set->jacobian(x);
    EXPECT_NEAR(g[0], 0.3 + 0.24 + 0.08 - 0.7, 1e-14);  // (3.37)
    EXPECT_EQ(J.row(0), v4(1, 0, -1, 0).transpose());
    EXPECT_EQ(g[3], -2.4);  // y projections overlap: off
    EXPECT_EQ(J.row(3), v4(0, 0, 0, 0).transpose());
    EXPECT_EQ(g[4], -2.4);  // offset rows off when the branch is chosen at x itself (mfd)
}

TEST(PatchSpacing, FixedBranchKeepsTheOffsetOfOverlappingProjections) {
    auto set = make(flexloc::testing::plate_setup(2.4, 2.4, 2, 0.24, 0.24, {}));
    const Vec start = v4(0.3, 0.3, 0.7, 0.4);  // y offset 0.1
    const Vec moved = v4(0.3, 0.3, 0.7, 0.45);  // y offset 0.15
    const Vec g = set->values_on_branch(moved, start);
    EXPECT_NEAR(g[4], 0.05, 1e-14);   // (c2y - c1y) - 0.1
    EXPECT_NEAR(g[5], -0.05, 1e-14);
    EXPECT_EQ(set->jacobian_on_branch(moved, start).row(4), v4(0, -1, 0, 1).transpose());
    EXPECT_NEAR(set->values_on_branch(start, start)[4], 0.0, 1e-15);
    EXPECT_EQ(set->values_on_branch(moved, start)[1], -2.4);  // x separated: no offset rows
}

TEST(PatchSpacing, SecondPatchFirstInBothDirections) {
    auto set = make(flexloc::testing::plate_setup(2.4, 2.4, 2, 0.24, 0.24, {}));
    const Vec x = v4(0.7, 0.8, 0.3, 0.3);
    const Vec g = set->values(x);
    const Mat J = set->jacobian(x);
    EXPECT_NEAR(g[0], 0.3 + 0.24 + 0.08 - 0.7, 1e-14);  // (3.38)
    EXPECT_EQ(J.row(0), v4(-1, 0, 1, 0).transpose());
    EXPECT_NEAR(g[3], 0.3 + 0.24 + 0.08 - 0.8, 1e-14);  // (3.40)
    EXPECT_EQ(J.row(3), v4(0, -1, 0, 1).transpose());
}

TEST(PatchSpacing, ThinGapIsViolatedAndBranchCanBeFixed) {
    auto set = make(flexloc::testing::plate_setup(2.4, 2.4, 2, 0.24, 0.24, {}));
    const Vec close = v4(0.3, 0.3, 0.58, 1.0);  // x gap 0.04 < 0.08
    EXPECT_NEAR(set->values(close)[0], 0.04, 1e-14);
    // Fixed at a start where pair2 is right of pair1, the row stays (3.37) after they cross.
    const Vec start = v4(0.3, 0.3, 0.7, 1.0);
    const Vec crossed = v4(0.9, 0.3, 0.3, 1.0);
    EXPECT_NEAR(set->values_on_branch(crossed, start)[0], 0.9 + 0.32 - 0.3, 1e-14);
    EXPECT_NEAR(set->values(crossed)[0], 0.3 + 0.32 - 0.9, 1e-14);
}

TEST(PatchSpacing, BeamBothOrdersAndThreePatches) {
    auto set = make(flexloc::testing::beam_setup(1.0, 3, 0.1, {0.35}));
    ASSERT_EQ(set->size(), 9);  // pairs (1,2), (1,3), (2,3), 3 rows each
    Vec x(3);
    x << 0.2, 0.6, 0.05;
    const Vec g = set->values(x);
    const Mat J = set->jacobian(x);
    const double h = 0.1 / 3;
    EXPECT_NEAR(g[0], 0.2 + 0.1 + h - 0.6, 1e-14);
    EXPECT_EQ(J.row(0), Eigen::RowVector3d(1, -1, 0));
    EXPECT_NEAR(g[3], 0.05 + 0.1 + h - 0.2, 1e-14);  // pair3 before pair1
    EXPECT_EQ(J.row(3), Eigen::RowVector3d(-1, 0, 1));
    EXPECT_NEAR(g[6], 0.05 + 0.1 + h - 0.6, 1e-14);
}

TEST(PatchSpacing, ElementCountsSeeMeshLinesCuttingAPatch) {
    auto set = make(flexloc::testing::plate_setup(2.4, 2.4, 2, 0.24, 0.24, {{1.2, 1.2}}));
    // y: pair2's lines 0.4 and 0.52 cut pair1 [0.3, 0.54]; pair1's 0.42 and 0.54 cut pair2.
    EXPECT_EQ(set->element_counts(v4(0.3, 0.3, 0.7, 0.4)), (std::vector<int>{2, 2, 4, 4}));
    // Offset of exactly half a patch: every line lands on a node of the other patch (Fig. 3.7).
    EXPECT_EQ(set->element_counts(v4(0.3, 0.3, 0.7, 0.42)), (std::vector<int>{2, 2, 2, 2}));
    // The disturbance line x = 1.2 cutting pair2 off its middle node adds one element.
    EXPECT_EQ(set->element_counts(v4(0.3, 0.3, 1.1, 1.5)), (std::vector<int>{2, 3, 2, 2}));
}
