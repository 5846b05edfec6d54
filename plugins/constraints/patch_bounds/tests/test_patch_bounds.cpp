// Def. 3.4.1 on hand-computed layouts (plate of Sec. 6.4: L = 2.4, patch 0.24, margin 0.01 L).
#include "factory.hpp"
#include "test_setups.hpp"

#include <gtest/gtest.h>

using flexloc::Vec;

namespace {
std::unique_ptr<flexloc::ConstraintSet> make(flexloc::ConstraintSetup s) {
    return flexloc::constraints::make_patch_bounds(s);
}
}  // namespace

TEST(PatchBounds, PlateValuesAndGradients) {
    auto set = make(flexloc::testing::plate_setup(2.4, 2.4, 1, 0.24, 0.24, {{1.2, 1.2}}));
    ASSERT_EQ(set->size(), 4);
    Vec x(2);
    x << 0.6, 2.2;
    const Vec g = set->values(x);
    EXPECT_NEAR(g[0], -0.6 + 0.024, 1e-14);               // -x + 0.01 L
    EXPECT_NEAR(g[1], 0.6 + 0.24 - 2.4 + 0.024, 1e-14);   // x + 2a - (L - 0.01 L)
    EXPECT_NEAR(g[2], -2.2 + 0.024, 1e-14);
    EXPECT_NEAR(g[3], 2.2 + 0.24 - 2.4 + 0.024, 1e-14);   // > 0: the patch would stick out
    EXPECT_GT(g[3], 0.0);
    flexloc::Mat expected(4, 2);
    expected << -1, 0, 1, 0, 0, -1, 0, 1;
    EXPECT_EQ(set->jacobian(x), expected);
    EXPECT_EQ(set->active(x, 1e-3), (std::vector<int>{3}));
}

TEST(PatchBounds, PrintedUpperBoundTypoFixed) {
    // The thesis prints +xi + 0.89 L < 0; the patch must end inside: xi <= 0.89 L is the limit.
    auto set = make(flexloc::testing::plate_setup(2.4, 2.4, 1, 0.24, 0.24, {}));
    Vec x(2);
    x << 0.89 * 2.4, 0.01 * 2.4;
    const Vec g = set->values(x);
    EXPECT_NEAR(g[1], 0.0, 1e-12);
    EXPECT_NEAR(g[2], 0.0, 1e-12);
}

TEST(PatchBounds, CentredPositionsShiftByHalfThePatch) {
    auto s = flexloc::testing::plate_setup(2.4, 2.4, 1, 0.24, 0.24, {});
    s.parameters.set("position_reference", std::string("center"));
    auto set = make(s);
    Vec x(2);
    x << 0.12 + 0.024, 1.0;  // centre such that the corner sits exactly on the margin
    EXPECT_NEAR(set->values(x)[0], 0.0, 1e-14);
}

TEST(PatchBounds, BeamWithPointPairs) {
    auto s = flexloc::testing::beam_setup(1.0, 2, 0.0, {0.35});
    s.structure.pairs[0] = flexloc::ParameterSet("actuator[1]", {});  // point pairs: no size
    s.structure.pairs[1] = flexloc::ParameterSet("actuator[2]", {});
    auto set = make(s);
    ASSERT_EQ(set->size(), 4);
    Vec x(2);
    x << 0.25, 0.995;
    const Vec g = set->values(x);
    EXPECT_NEAR(g[0], -0.24, 1e-14);
    EXPECT_NEAR(g[3], 0.005, 1e-14);  // 0.995 - (1 - 0.01)
}

TEST(PatchBounds, UnknownStructureSizeIsAConfigError) {
    auto s = flexloc::testing::plate_setup(2.4, 2.4, 1, 0.24, 0.24, {});
    s.structure.structure = flexloc::ParameterSet("structure", {});
    EXPECT_THROW(make(s), flexloc::ConfigError);
    s.parameters.set("structure_size", std::vector<double>{2.4, 1.2});
    auto set = make(s);
    Vec x(2);
    x << 0.5, 0.5;
    EXPECT_NEAR(set->values(x)[3], 0.5 + 0.24 - 1.2 + 0.012, 1e-14);
}
