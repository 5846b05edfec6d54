// Tests of the engine's "did you mean" suggestions (config_suggestions.cpp).
#include "flexloc/engine/config.hpp"

#include <gtest/gtest.h>

// ---- edit distance --------------------------------------------------------------------------------------

TEST(EditDistance, Basics) {
    using flexloc::engine::closest_match;
    using flexloc::engine::edit_distance;
    EXPECT_EQ(edit_distance("alpha", "alpha"), 0);
    EXPECT_EQ(edit_distance("alhpa", "alpha"), 1);  // transposition
    EXPECT_EQ(edit_distance("Alpha", "alpha"), 0);  // case-insensitive
    EXPECT_EQ(edit_distance("", "abc"), 3);
    EXPECT_EQ(edit_distance("kitten", "sitting"), 3);
    EXPECT_EQ(closest_match("contoller", {"structure", "controller"}), "controller");
    EXPECT_EQ(closest_match("xy", {"ab", "cd"}), "");
    EXPECT_EQ(closest_match("zzzzzz", {"alpha", "beta"}), "");
}
