// Tables 6.3-6.5 of the thesis (Sec. 6.1, beam_6_1 at its start point (0.25 L, 0.65 L)):
// diagonal and exact Gramians and ARE solutions, reproduced through `flexloc eval --tables --json`.
#include "cli_runner.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

using flexloc::e2e::run_cli;

namespace {

// The printed columns: 10 physical modes (one value per mode; both states of a mode share the
// diagonal value, the exact ones are printed per state) and the weight state.
struct Column {
    std::vector<double> values;  // 21 entries in state order
};

const std::vector<double> lc1_exact = {37.960867057, 38.002235112, 0.221364906, 0.221801717, 0.000215508, 0.000215792,
                                       0.000489904, 0.000490298, 0.000029829, 0.000029845, 0.000000929, 0.000000929,
                                       0.000002039, 0.000002040, 0.000000190, 0.000000190, 0.000000035, 0.000000035,
                                       0.000000059, 0.000000059};
const std::vector<double> lc1_diag = {38.002235112, 0.221801717, 0.000215792, 0.000490298, 0.000029845,
                                      0.000000929,  0.000002040, 0.000000190, 0.000000035, 0.000000059};
const std::vector<double> lc2 = {0.672928630, 0.013444969, 0.000374167, 0.000114848, 0.000033285,
                                 0.000012212, 0.000006523, 0.000000685, 0.000000691, 0.000001040};
const std::vector<double> lo1_exact = {105.768859550, 105.768436477, 29.244158841, 29.244041865, 3.089990333, 3.089977973,
                                       5.727889883,   5.727866972,   3.039647668,  3.039635509,  1.676004035, 1.675997331,
                                       2.534132049,   2.534121912,   0.546964813,  0.546962625,  0.570537331, 0.570535049,
                                       1.519823834,   1.519817755};
const std::vector<double> lo1_diag = {105.768436477, 29.244041865, 3.089977973, 5.727866972, 3.039635509,
                                      1.675997331,   2.534121912,  0.546962625, 0.570535049, 1.519817755};
const std::vector<double> lo2 = {6385.104178775,   32658.688690963,  23293.478752352,  71417.128357314,  123370.055013618,
                                 194617.219635262, 356790.564668366, 109115.662614320, 282244.518007481, 986960.440108941};
const std::vector<double> care_exact = {0.973948238,    0.964826213,    15.549453178,   15.386421584,   76.037720356,
                                        76.503568937,   246.864452683,  246.903607877,  599.812132295,  600.491869182,
                                        1237.977434456, 1242.017117567, 2307.051272207, 2309.048596506, 3753.984103348,
                                        3764.284656080, 6174.582300492, 6192.361426401, 9609.137563640, 9639.461867987};
const std::vector<double> care_diag = {0.974016611,    15.581736146,   78.767846682,   248.932295078,  607.306501573,
                                       1258.333989375, 2331.139347259, 3917.597090254, 6319.062558022, 9692.958249637};
const std::vector<double> fare_exact = {1.026447863, 1.016834125, 0.064014178, 0.063343008, 0.012214061, 0.012288891,
                                        0.003969901, 0.003970530, 0.001618290, 0.001620123, 0.000776790, 0.000779325,
                                        0.000421768, 0.000422133, 0.000235816, 0.000236463, 0.000151171, 0.000151606,
                                        0.000101271, 0.000101591};
const std::vector<double> fare_diag = {1.026519921, 0.064147081, 0.012652605, 0.004003154, 0.001638509,
                                       0.000789563, 0.000426172, 0.000246094, 0.000154708, 0.000102154};

std::vector<double> per_state(const std::vector<double>& per_mode) {
    std::vector<double> out;
    for (double v : per_mode) out.insert(out.end(), {v, v});
    return out;
}

// "To the printed digits": the printed value is our value rounded to 9 decimals, so they differ
// by at most half a unit of the last printed digit (plus 1e-15 relative for the largest entries,
// where 9 decimals exceed double precision).
void expect_printed(const nlohmann::json& got, const std::vector<double>& printed, const char* name) {
    ASSERT_GE(got.size(), printed.size()) << name;
    for (size_t i = 0; i < printed.size(); ++i) {
        const double g = got[i].get<double>();
        EXPECT_NEAR(g, printed[i], 0.5e-9 + 1e-15 * std::abs(printed[i])) << name << " state " << i + 1;
    }
}

class ThesisTables : public ::testing::Test {
protected:
    static void SetUpTestSuite() {
        const auto r = run_cli("eval configs/thesis/beam_6_1.toml --tables --json");
        ASSERT_EQ(r.exit_code, 0) << r.err;
        result_ = new nlohmann::json(r.json());
    }
    static void TearDownTestSuite() { delete result_; }
    const nlohmann::json& tables() const { return (*result_)["tables"]; }
    static nlohmann::json* result_;
};
nlohmann::json* ThesisTables::result_ = nullptr;

}  // namespace

TEST_F(ThesisTables, StateLayout) { EXPECT_EQ(tables()["lc1_exact"].size(), 21u); }

TEST_F(ThesisTables, Table63ControllabilityGramians) {
    expect_printed(tables()["lc1_exact"], lc1_exact, "lc1_exact");
    expect_printed(tables()["lc1_diag"], per_state(lc1_diag), "lc1_diag");
    expect_printed(tables()["lc2_exact"], per_state(lc2), "lc2_exact");
    expect_printed(tables()["lc2_diag"], per_state(lc2), "lc2_diag");
    EXPECT_EQ(tables()["lc2_exact"][20].get<double>(), 0.0);  // u cannot reach the weight state
    EXPECT_EQ(tables()["lc2_diag"][20].get<double>(), 0.0);
}

TEST_F(ThesisTables, Table64ObservabilityGramians) {
    expect_printed(tables()["lo1_exact"], lo1_exact, "lo1_exact");
    expect_printed(tables()["lo1_diag"], per_state(lo1_diag), "lo1_diag");
    // The (C2, A) entries reach 1e6 where 9 printed decimals are 15-16 significant digits: the
    // thesis' own exact and diagonal columns differ there by 1 unit (986960.440108941 vs ...942),
    // and even the closed form (4.62) evaluated in another operation order differs from the printed
    // value by 6e-14 relative. Compare to 2e-13 relative (or the printed digits where larger).
    for (const char* name : {"lo2_exact", "lo2_diag"}) {
        const auto& got = tables()[name];
        for (size_t i = 0; i < 20; ++i)
            EXPECT_NEAR(got[i].get<double>(), per_state(lo2)[i], std::max(0.5e-9, 2e-13 * per_state(lo2)[i])) << name << " " << i + 1;
    }
}

TEST_F(ThesisTables, Table65AreSolutions) {
    // Exact CARE to 1e-6 relative: its last printed digits are the thesis solver's noise.
    const auto& care = tables()["care_exact"];
    for (size_t i = 0; i < 20; ++i) EXPECT_NEAR(care[i].get<double>(), care_exact[i], 1e-6 * care_exact[i]) << "care_exact " << i + 1;
    expect_printed(tables()["care_diag"], per_state(care_diag), "care_diag");
    expect_printed(tables()["fare_exact"], fare_exact, "fare_exact");
    expect_printed(tables()["fare_diag"], per_state(fare_diag), "fare_diag");
    // Where l_c = 0 the diagonal s_i does not enter the controller and is printed as 0.
    EXPECT_EQ(tables()["care_diag"][20].get<double>(), 0.0);
    EXPECT_NEAR(tables()["fare_exact"][20].get<double>(), 0.0, 1e-12);
    EXPECT_EQ(tables()["fare_diag"][20].get<double>(), 0.0);
}

TEST_F(ThesisTables, WeightStateEntriesAsInvariantProducts) {
    // The weight-state entries depend on the realization of W_dist = 10/(0.03 s + 1); the thesis'
    // realization has l_c(A, B1) = 5.023035733. Products with l_c are realization invariant
    // (DESIGN.md §2). Tolerance: the printed significant digits of the smaller factor.
    const double lc1 = tables()["lc1_exact"][20].get<double>();
    EXPECT_NEAR(tables()["lc1_diag"][20].get<double>(), lc1, 1e-12 * lc1);  // 1x1 block: exact = diagonal
    const double thesis_lc1 = 5.023035733;
    auto check = [&](const char* name, double printed, double rel) {
        const double product = tables()[name][20].get<double>() * lc1;
        EXPECT_NEAR(product, printed * thesis_lc1, rel * printed * thesis_lc1) << name;
    };
    check("lo1_exact", 0.000034378, 2e-5);
    check("lo1_diag", 0.000034378, 2e-5);
    check("lo2_exact", 0.018009699, 1e-7);
    check("lo2_diag", 0.018009699, 1e-7);
    check("care_exact", 0.004290010, 2e-6);
}
