// The memory budget and the size refusal that structure plugins call before building a model.
#include "flexloc/model_size.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <sys/resource.h>

using flexloc::ConfigError;
using flexloc::format_bytes;
using flexloc::memory_budget_bytes;
using flexloc::model_size_problem;
using flexloc::ParameterSet;
using flexloc::require_model_fits;
using flexloc::SourceLocation;

TEST(ModelSize, FormatsBytesInDecimalUnits) {
    EXPECT_EQ(format_bytes(512), "512 bytes");
    EXPECT_EQ(format_bytes(12e3), "12.0 kB");
    EXPECT_EQ(format_bytes(3.6e9), "3.60 GB");
    EXPECT_EQ(format_bytes(250e12), "250 TB");
}

TEST(ModelSize, BudgetFollowsTheProcessDataLimit) {
    const std::uint64_t unlimited = memory_budget_bytes();
    EXPECT_GT(unlimited, std::uint64_t{1} << 28);  // any machine that builds flexloc has 256 MB
    rlimit saved{};
    ASSERT_EQ(::getrlimit(RLIMIT_DATA, &saved), 0);
    const rlim_t cap = rlim_t{3} << 30;
    if (saved.rlim_max != RLIM_INFINITY && saved.rlim_max < cap) GTEST_SKIP() << "hard RLIMIT_DATA below 3 GiB";
    rlimit lowered = saved;
    lowered.rlim_cur = cap;
    ASSERT_EQ(::setrlimit(RLIMIT_DATA, &lowered), 0);
    const std::uint64_t capped = memory_budget_bytes();
    ASSERT_EQ(::setrlimit(RLIMIT_DATA, &saved), 0);
    EXPECT_LE(capped, cap);
    EXPECT_EQ(capped, std::min<std::uint64_t>(unlimited, cap));
}

TEST(ModelSize, RefusesWhatExceedsTheBudgetNamingKeyAndEstimate) {
    const double budget = static_cast<double>(memory_budget_bytes());
    EXPECT_EQ(model_size_problem(0.5 * budget, "half"), "");
    const std::string problem = model_size_problem(1e3 * budget, "a mesh of 1e9 x 8 elements");
    EXPECT_NE(problem.find("would need about"), std::string::npos) << problem;
    EXPECT_NE(problem.find("a mesh of 1e9 x 8 elements"), std::string::npos) << problem;
    EXPECT_NE(problem.find(format_bytes(budget)), std::string::npos) << problem;
    EXPECT_NE(model_size_problem(std::nan(""), "nan"), "");  // a broken estimate is never waved through
    EXPECT_NE(model_size_problem(INFINITY, "inf"), "");

    ParameterSet structure("structure", SourceLocation{"plate.toml", 15, 1});
    structure.set("elements_x", 1000000000LL, SourceLocation{"plate.toml", 26, 1});
    EXPECT_NO_THROW(require_model_fits(structure, "elements_x", 1e3, "small", "fewer"));
    try {
        require_model_fits(structure, "elements_x", 1e3 * budget, "big", "use fewer elements");
        ADD_FAILURE() << "not refused";
    } catch (const ConfigError& e) {
        EXPECT_EQ(e.key(), "structure.elements_x");
        EXPECT_EQ(e.where().line, 26);
        EXPECT_EQ(e.fix(), "use fewer elements");
    }
}
