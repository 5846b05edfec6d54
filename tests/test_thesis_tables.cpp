// Tables 6.3-6.5 of the thesis (Sec. 6.1, beam_6_1 at its start point (0.25 L, 0.65 L)):
// diagonal and exact Gramians and ARE solutions, reproduced through `flexloc eval --tables --json`
// (the coprime plugin's tables "table_6_3".."table_6_5"), and printed by `flexloc eval --tables`.
#include "cli_runner.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <string>
#include <utility>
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
void expect_printed(const std::vector<double>& got, const std::vector<double>& printed, const char* name) {
    ASSERT_GE(got.size(), printed.size()) << name;
    for (size_t i = 0; i < printed.size(); ++i) {
        const double g = got[i];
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
    // A column by the thesis' name of it: lc1 = (A, B1), lc2 = (A, B2), lo1 = (C1, A), lo2 = (C2, A).
    std::vector<double> column(const std::string& name) const {
        static const std::map<std::string, std::pair<const char*, const char*>> where = {
            {"lc1_exact", {"table_6_3", "(A, B1) exact"}}, {"lc1_diag", {"table_6_3", "(A, B1) diagonal"}},
            {"lc2_exact", {"table_6_3", "(A, B2) exact"}}, {"lc2_diag", {"table_6_3", "(A, B2) diagonal"}},
            {"lo1_exact", {"table_6_4", "(C1, A) exact"}}, {"lo1_diag", {"table_6_4", "(C1, A) diagonal"}},
            {"lo2_exact", {"table_6_4", "(C2, A) exact"}}, {"lo2_diag", {"table_6_4", "(C2, A) diagonal"}},
            {"care_exact", {"table_6_5", "CARE exact"}},   {"care_diag", {"table_6_5", "CARE diagonal"}},
            {"fare_exact", {"table_6_5", "FARE exact"}},   {"fare_diag", {"table_6_5", "FARE diagonal"}}};
        const auto& [key, label] = where.at(name);
        return flexloc::e2e::table_column(tables(), key, label);
    }
    static nlohmann::json* result_;
};
nlohmann::json* ThesisTables::result_ = nullptr;

}  // namespace

TEST_F(ThesisTables, StateLayout) {
    // One row per state of the block-diagonalized plant, labelled by it: 10 modes (q, v), then W_dist.
    for (const char* key : {"table_6_3", "table_6_4", "table_6_5"}) {
        const auto& rows = tables()[key]["rows"];
        ASSERT_EQ(rows.size(), 21u) << key;
        EXPECT_EQ(rows[0], "mode1.q") << key;
        EXPECT_EQ(rows[1], "mode1.v") << key;
        EXPECT_EQ(rows[19], "mode10.v") << key;
        EXPECT_EQ(rows[20], "W_dist1") << key;
        EXPECT_EQ(tables()[key]["columns"].size(), 4u) << key;
    }
    EXPECT_EQ(column("lc1_exact").size(), 21u);
}

TEST(ThesisTablesText, EvalTablesPrintsTables63To65AndTheGammaNote) {
    // The terminal form: each table under its title, its column labels, one labelled line per state
    // with the thesis' 9 decimals; and the plugin's note on what its gamma is.
    const auto r = run_cli("eval configs/thesis/beam_6_1.toml --tables");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    for (const char* part : {"Controllability Gramians (Table 6.3)", "Observability Gramians (Table 6.4)",
                             "ARE solutions (Table 6.5)", "(A, B1) exact", "(A, B1) diagonal", "(C2, A) diagonal",
                             "CARE exact", "FARE diagonal", "coprime-factor gamma", "not a bound on the closed-loop"})
        EXPECT_NE(r.out.find(part), std::string::npos) << "missing '" << part << "' in:\n" << r.out;
    // Table 6.3's first row: mode 1's q state, (A, B1) exact then diagonal, as the thesis prints them.
    const size_t table = r.out.find("Controllability Gramians (Table 6.3)");
    const size_t row = r.out.find("mode1.q", table);
    ASSERT_NE(row, std::string::npos) << r.out;
    const std::string line = r.out.substr(row, r.out.find('\n', row) - row);
    EXPECT_NE(line.find("37.960867057"), std::string::npos) << line;
    EXPECT_LT(line.find("37.960867057"), line.find("38.002235112")) << line;
    EXPECT_NE(r.out.find("note: gamma"), std::string::npos) << r.out;
}

TEST_F(ThesisTables, Table63ControllabilityGramians) {
    expect_printed(column("lc1_exact"), lc1_exact, "lc1_exact");
    expect_printed(column("lc1_diag"), per_state(lc1_diag), "lc1_diag");
    expect_printed(column("lc2_exact"), per_state(lc2), "lc2_exact");
    expect_printed(column("lc2_diag"), per_state(lc2), "lc2_diag");
    EXPECT_EQ(column("lc2_exact")[20], 0.0);  // u cannot reach the weight state
    EXPECT_EQ(column("lc2_diag")[20], 0.0);
}

TEST_F(ThesisTables, Table64ObservabilityGramians) {
    expect_printed(column("lo1_exact"), lo1_exact, "lo1_exact");
    expect_printed(column("lo1_diag"), per_state(lo1_diag), "lo1_diag");
    // The (C2, A) entries reach 1e6 where 9 printed decimals are 15-16 significant digits: the
    // thesis' own exact and diagonal columns differ there by 1 unit (986960.440108941 vs ...942),
    // and even the closed form (4.62) evaluated in another operation order differs from the printed
    // value by 6e-14 relative. Compare to 2e-13 relative (or the printed digits where larger).
    for (const char* name : {"lo2_exact", "lo2_diag"}) {
        const std::vector<double> got = column(name);
        for (size_t i = 0; i < 20; ++i)
            EXPECT_NEAR(got[i], per_state(lo2)[i], std::max(0.5e-9, 2e-13 * per_state(lo2)[i])) << name << " " << i + 1;
    }
}

TEST_F(ThesisTables, Table65AreSolutions) {
    // Exact CARE to 1e-6 relative: its last printed digits are the thesis solver's noise.
    const std::vector<double> care = column("care_exact");
    for (size_t i = 0; i < 20; ++i) EXPECT_NEAR(care[i], care_exact[i], 1e-6 * care_exact[i]) << "care_exact " << i + 1;
    expect_printed(column("care_diag"), per_state(care_diag), "care_diag");
    expect_printed(column("fare_exact"), fare_exact, "fare_exact");
    expect_printed(column("fare_diag"), per_state(fare_diag), "fare_diag");
    // Where l_c = 0 the diagonal s_i does not enter the controller and is printed as 0.
    EXPECT_EQ(column("care_diag")[20], 0.0);
    EXPECT_NEAR(column("fare_exact")[20], 0.0, 1e-12);
    EXPECT_EQ(column("fare_diag")[20], 0.0);
}

TEST_F(ThesisTables, WeightStateEntriesAsInvariantProducts) {
    // The weight-state entries depend on the realization of W_dist = 10/(0.03 s + 1); the thesis'
    // realization has l_c(A, B1) = 5.023035733. Products with l_c are realization invariant
    // (DESIGN.md §2). Tolerance: the printed significant digits of the smaller factor.
    const double lc1 = column("lc1_exact")[20];
    EXPECT_NEAR(column("lc1_diag")[20], lc1, 1e-12 * lc1);  // 1x1 block: exact = diagonal
    const double thesis_lc1 = 5.023035733;
    auto check = [&](const char* name, double printed, double rel) {
        const double product = column(name)[20] * lc1;
        EXPECT_NEAR(product, printed * thesis_lc1, rel * printed * thesis_lc1) << name;
    };
    check("lo1_exact", 0.000034378, 2e-5);
    check("lo1_diag", 0.000034378, 2e-5);
    check("lo2_exact", 0.018009699, 1e-7);
    check("lo2_diag", 0.018009699, 1e-7);
    check("care_exact", 0.004290010, 2e-6);
}
