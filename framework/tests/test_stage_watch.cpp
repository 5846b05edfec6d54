// The long-stage reports of the single-case commands (engine/stage_watch.hpp, issue 14 item 6).
#include "engine/stage_watch.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <string>
#include <thread>

namespace {

using flexloc::engine::report_long_stages;
using flexloc::engine::StageReporting;
using flexloc::engine::StageWatch;

// Everything written to `f` so far.
std::string contents(std::FILE* f) {
    std::fflush(f);
    std::rewind(f);
    std::string text;
    char buffer[512];
    while (const std::size_t n = std::fread(buffer, 1, sizeof buffer, f)) text.append(buffer, n);
    return text;
}

void run_stage(const std::string& name, std::chrono::milliseconds length) {
    const StageWatch watch(name);
    std::this_thread::sleep_for(length);
}

// The thresholds are far below the stage lengths (the watcher looks every 0.2 s), so the
// expectations hold on a loaded machine too.
TEST(StageWatch, ALongStageIsReportedWhileItRunsAndWhenItEnds) {
    std::FILE* out = std::tmpfile();
    ASSERT_NE(out, nullptr);
    report_long_stages({out, 0.05, 0.3});
    run_stage("the modal analysis (plate_fe)", std::chrono::milliseconds(1000));
    report_long_stages({});
    const std::string text = contents(out);
    EXPECT_NE(text.find("flexloc: the modal analysis (plate_fe): running for"), std::string::npos) << text;
    EXPECT_NE(text.find("flexloc: the modal analysis (plate_fe): done after"), std::string::npos) << text;
    std::fclose(out);
}

TEST(StageWatch, AShortStageAndAnyStageWithReportingOffStaySilent) {
    std::FILE* out = std::tmpfile();
    ASSERT_NE(out, nullptr);
    report_long_stages({out, 5.0, 5.0});
    run_stage("a short stage", std::chrono::milliseconds(300));
    report_long_stages({});
    run_stage("a stage while reporting is off", std::chrono::milliseconds(600));
    EXPECT_EQ(contents(out), "");
    std::fclose(out);
}

TEST(StageWatch, StagesOfSeveralThreadsAreEachReported) {
    std::FILE* out = std::tmpfile();
    ASSERT_NE(out, nullptr);
    report_long_stages({out, 0.05, 10.0});
    std::thread a(run_stage, "stage A", std::chrono::milliseconds(800));
    std::thread b(run_stage, "stage B", std::chrono::milliseconds(800));
    a.join();
    b.join();
    report_long_stages({});
    const std::string text = contents(out);
    EXPECT_NE(text.find("flexloc: stage A: done after"), std::string::npos) << text;
    EXPECT_NE(text.find("flexloc: stage B: done after"), std::string::npos) << text;
    std::fclose(out);
}

}  // namespace
