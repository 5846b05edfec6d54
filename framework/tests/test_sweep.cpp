// Unit tests of the sweep engine pieces: grid parsing, point order, journal resume.
#include "engine/scheduler.hpp"
#include "engine/sweep.hpp"

#include "flexloc/errors.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cstdlib>

#include <filesystem>
#include <fstream>
#include <sstream>

namespace fs = std::filesystem;
using namespace flexloc;
using namespace flexloc::engine;

namespace {

const std::vector<std::string> kVariables = {"pair1.x", "pair2.x"};

std::string message_of(const std::string& spec) {
    try {
        parse_grid_axis(spec, kVariables);
    } catch (const Error& e) {
        return e.what();
    }
    return "";
}

std::string read(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

fs::path fresh_dir(const std::string& name) {
    const fs::path dir = fs::path(FLEXLOC_BINARY_DIR) / "tests" / "sweep_unit" / name;
    fs::remove_all(dir);
    return dir;
}

}  // namespace

TEST(GridAxis, ParsesNamedAndPositionalVariables) {
    const GridAxis named = parse_grid_axis("pair2.x=0.05:0.95:91", kVariables);
    EXPECT_EQ(named.index, 1);
    EXPECT_EQ(named.count, 91);
    EXPECT_DOUBLE_EQ(named.step(), 0.01);
    EXPECT_EQ(named.value(0), 0.05);
    EXPECT_EQ(named.value(90), 0.95);  // the end exactly, not start + 90 * step
    const GridAxis positional = parse_grid_axis("x1=0:1:3", kVariables);
    EXPECT_EQ(positional.variable, "pair1.x");
    EXPECT_EQ(positional.value(1), 0.5);
}

TEST(GridAxis, InteriorValuesAreTheDecimalsTheGridMeans) {
    // 0.05:0.95:91 steps by 0.01: every value is the double nearest to its two-decimal value, so
    // CSVs and tables print 0.35, not 0.34999999999999998.
    const GridAxis a = parse_grid_axis("x1=0.05:0.95:91", kVariables);
    for (int k = 0; k < a.count; ++k) {
        const double decimal = std::strtod(fmt::format("{:.2f}", 0.05 + 0.01 * k).c_str(), nullptr);
        EXPECT_EQ(a.value(k), decimal) << k;
        EXPECT_LE(format_number(a.value(k)).size(), 4u) << k << ": " << format_number(a.value(k));  // "0.35", "0.9"
    }
    EXPECT_EQ(format_number(a.value(30)), "0.35");
    // Values that are not short decimals keep their computed value (thirds of 1).
    const GridAxis thirds = parse_grid_axis("x1=0:1:4", kVariables);
    EXPECT_EQ(thirds.value(1), 1.0 / 3.0);
}

TEST(GridAxis, MalformedSpecsSayWhatIsWrong) {
    EXPECT_NE(message_of("pair1.x").find("expected NAME=START:STOP:COUNT"), std::string::npos);
    EXPECT_NE(message_of("pair3.x=0:1:3").find("unknown design variable 'pair3.x'"), std::string::npos);
    EXPECT_NE(message_of("x3=0:1:3").find("out of range"), std::string::npos);
    EXPECT_NE(message_of("x1=0:1").find("START:STOP:COUNT"), std::string::npos);
    EXPECT_NE(message_of("x1=0:1:").find("START:STOP:COUNT"), std::string::npos);
    EXPECT_NE(message_of("x1=a:1:3").find("START 'a' is not a finite number"), std::string::npos);
    EXPECT_NE(message_of("x1=0:1:2.5").find("whole number"), std::string::npos);
    EXPECT_NE(message_of("x1=0:1:0").find("whole number"), std::string::npos);
    EXPECT_NE(message_of("x1=0:1:1").find("one point cannot span"), std::string::npos);
}

TEST(SweepGrid, FirstAxisVariesSlowest) {
    SweepGrid grid;
    grid.base = Vec::Constant(3, 7.0);
    grid.axes = {parse_grid_axis("x3=0:1:2", {"a", "b", "c"}), parse_grid_axis("x1=10:30:3", {"a", "b", "c"})};
    ASSERT_EQ(grid.size(), 6);
    const Vec p4 = grid.point(4);  // (x3 index 1, x1 index 1)
    EXPECT_EQ(p4[2], 1.0);
    EXPECT_EQ(p4[0], 20.0);
    EXPECT_EQ(p4[1], 7.0);  // not swept: the base value
    EXPECT_EQ(grid.point(2)[0], 30.0);
    EXPECT_EQ(grid.point(2)[2], 0.0);
}

TEST(FormatNumber, ShortestRoundTrip) {
    EXPECT_EQ(format_number(0.35), "0.35");
    EXPECT_EQ(format_number(0.1 + 0.2), "0.30000000000000004");
    EXPECT_EQ(std::stod(format_number(1.0 / 3.0)), 1.0 / 3.0);
    EXPECT_EQ(format_number(std::nan("")), "nan");
}

TEST(SweepJournal, ResumeKeepsCompleteLinesAndDropsATornOne) {
    const fs::path dir = fresh_dir("torn");
    {
        SweepJournal journal(dir, "identity A");
        EXPECT_TRUE(journal.open(false).empty());
        journal.append({{0, "0,a"}, {2, "2,c"}});
    }
    // An interruption in the middle of a write leaves a line without its newline.
    {
        std::ofstream out(dir / "sweep.journal", std::ios::app | std::ios::binary);
        out << "1,b-torn";
    }
    SweepJournal resumed(dir, "identity A");
    const auto rows = resumed.open(true);
    ASSERT_EQ(rows.size(), 2u);
    EXPECT_EQ(rows.at(0), "0,a");
    EXPECT_EQ(rows.at(2), "2,c");
    resumed.append({{1, "1,b"}});  // must not be glued to the torn text
    auto all = rows;
    all[1] = "1,b";
    resumed.finish("index,v", all, 3);
    EXPECT_EQ(read(dir / "sweep.csv"), "index,v\n0,a\n1,b\n2,c\n");
    EXPECT_FALSE(fs::exists(dir / "sweep.journal"));
}

TEST(SweepJournal, RefusesToResumeAnotherSweep) {
    const fs::path dir = fresh_dir("other");
    {
        SweepJournal journal(dir, "identity A");
        journal.open(false);
        journal.append({{0, "0,a"}});
    }
    SweepJournal other(dir, "identity B");
    EXPECT_THROW(other.open(true), Error);
    SweepJournal fresh(dir, "identity B");
    EXPECT_TRUE(fresh.open(false).empty());  // without --resume the old journal is discarded
}

TEST(SweepJournal, ResumingAFinishedSweepRecomputesNothing) {
    const fs::path dir = fresh_dir("finished");
    {
        SweepJournal journal(dir, "identity A");
        journal.open(false);
        journal.append({{0, "0,a"}, {1, "1,b"}});
        journal.finish("index,v", {{0, "0,a"}, {1, "1,b"}}, 2);
    }
    SweepJournal again(dir, "identity A");
    EXPECT_EQ(again.open(true).size(), 2u);
}

TEST(Scheduler, ThreadsReturnEveryResultInIndexOrder) {
    std::vector<std::int64_t> indices;
    for (int i = 0; i < 200; ++i) indices.push_back(199 - i);
    const auto results = run_threads(indices, 4, [](int, std::int64_t k) { return std::to_string(k * k); });
    ASSERT_EQ(results.size(), 200u);
    for (const auto& [k, v] : results) EXPECT_EQ(v, std::to_string(k * k));
}

TEST(Scheduler, AnExceptionInOneItemStopsTheRun) {
    std::vector<std::int64_t> indices = {0, 1, 2, 3};
    EXPECT_THROW(run_threads(indices, 2,
                             [](int, std::int64_t k) -> std::string {
                                 if (k == 2) throw Error("boom");
                                 return "ok";
                             }),
                 Error);
}

TEST(SweepJournal, OneWriterPerDirectory) {
    const fs::path dir = fresh_dir("locked");
    SweepJournal first(dir, "identity A");
    first.open(false);
    SweepJournal second(dir, "identity A");
    EXPECT_THROW(second.open(true), Error);
}

TEST(SweepJournal, AGarbageLineIsNamedNotAStollError) {
    const fs::path dir = fresh_dir("garbage");
    {
        SweepJournal journal(dir, "identity A");
        journal.open(false);
        journal.append({{0, "0,a"}});
    }
    {
        std::ofstream out(dir / "sweep.journal", std::ios::app | std::ios::binary);
        out << "not a row\n1,b\n";
    }
    SweepJournal resumed(dir, "identity A");
    try {
        resumed.open(true);
        ADD_FAILURE() << "a garbage journal line was accepted";
    } catch (const Error& e) {
        const std::string message = e.what();
        EXPECT_NE(message.find("line 3"), std::string::npos) << message;
        EXPECT_NE(message.find("not a row"), std::string::npos) << message;
        EXPECT_NE(message.find("--resume"), std::string::npos) << message;
    }
    // An index far beyond the grid is refused when the sweep ends, naming the journal.
    const fs::path beyond = fresh_dir("beyond");
    SweepJournal journal(beyond, "identity A");
    journal.open(false);
    EXPECT_THROW(journal.finish("index,v", {{0, "0,a"}, {99999999999, "99999999999,z"}}, 2), Error);
}

TEST(GridAxis, HugePositionalIndexIsOutOfRangeNotAnException) {
    EXPECT_NE(message_of("x99999999999999999999=0:1:3").find("out of range"), std::string::npos);
}

TEST(Scheduler, OneProcessCollectsEveryPointAsItFinishes) {
    // The journal gets each point before the next one starts (one thread), and each on its own:
    // a kill loses at most the points in flight (issue 14 item 8).
    std::vector<std::int64_t> pending;
    for (int i = 0; i < 150; ++i) pending.push_back(i);
    std::vector<std::int64_t> collected;
    std::size_t calls = 0;
    run_distributed(
        Cluster::instance(), pending, 1, 64,
        [&](int, std::int64_t k) {
            EXPECT_EQ(collected.size(), static_cast<std::size_t>(k)) << "point " << k << " started before the last was collected";
            return std::to_string(k);
        },
        [&](const std::map<std::int64_t, std::string>& batch) {
            ++calls;
            EXPECT_EQ(batch.size(), 1u);
            for (const auto& [k, line] : batch) {
                EXPECT_EQ(line, std::to_string(k));
                collected.push_back(k);
            }
        });
    EXPECT_EQ(calls, pending.size());
    EXPECT_EQ(collected.size(), pending.size());

    // On several threads every point is still collected exactly once, one call per point.
    std::map<std::int64_t, std::string> all;
    calls = 0;
    run_distributed(
        Cluster::instance(), pending, 3, 64, [](int, std::int64_t k) { return std::to_string(2 * k); },
        [&](const std::map<std::int64_t, std::string>& batch) {
            ++calls;
            all.insert(batch.begin(), batch.end());
        });
    EXPECT_EQ(calls, pending.size());
    ASSERT_EQ(all.size(), pending.size());
    for (const auto& [k, line] : all) EXPECT_EQ(line, std::to_string(2 * k));
}

TEST(Scheduler, AFailingCollectStopsTheRun) {
    // A journal write that fails (disk full) must end the sweep, not be lost.
    std::vector<std::int64_t> pending = {0, 1, 2, 3, 4, 5};
    int computed = 0;
    EXPECT_THROW(run_distributed(
                     Cluster::instance(), pending, 1, 64,
                     [&](int, std::int64_t k) {
                         ++computed;
                         return std::to_string(k);
                     },
                     [](const std::map<std::int64_t, std::string>& batch) {
                         if (batch.begin()->first == 2) throw Error("cannot write sweep.journal: No space left on device");
                     }),
                 Error);
    EXPECT_EQ(computed, 3);
}
