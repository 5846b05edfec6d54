#include "factory.hpp"
#include "test_setups.hpp"

#include <gtest/gtest.h>

using flexloc::Vec;

TEST(Linear, ValuesJacobianAndNames) {
    auto s = flexloc::testing::plate_setup(2.4, 2.4, 2, 0.24, 0.24, {});
    s.parameters.set("A", std::vector<double>{1, 1, 0, 0, 0, 0, 1, -1});
    s.parameters.set("b", std::vector<double>{1.0, 0.2});
    auto set = flexloc::constraints::make_linear(s);
    ASSERT_EQ(set->size(), 2);
    Vec x(4);
    x << 0.3, 0.4, 0.9, 0.5;
    const Vec g = set->values(x);
    EXPECT_NEAR(g[0], 0.7 - 1.0, 1e-15);
    EXPECT_NEAR(g[1], 0.4 - 0.2, 1e-15);
    EXPECT_EQ(set->jacobian(x).row(1), Eigen::RowVector4d(0, 0, 1, -1));
    EXPECT_EQ(set->names()[1], "linear[2]: +1 pair2.x -1 pair2.y <= 0.2");
}

TEST(Linear, WrongShapeIsAConfigError) {
    auto s = flexloc::testing::plate_setup(2.4, 2.4, 2, 0.24, 0.24, {});
    s.parameters.set("A", std::vector<double>{1, 1, 0});
    s.parameters.set("b", std::vector<double>{1.0});
    EXPECT_THROW(flexloc::constraints::make_linear(s), flexloc::ConfigError);
}
