// The disturbance_spectrum weighting from its config values: the spectrum file (relative to the
// config file, rad/s or Hz, header and comments), the fitted W_dist in the generalized plant and
// the notes, and every bad file or fit as a ConfigError naming the file, line and key.
#include "spectrum_weighting.hpp"
#include "synthetic_plant.hpp"

#include "flexloc/errors.hpp"
#include "flexloc/weights.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <unistd.h>

namespace {

using namespace flexloc;
namespace fs = std::filesystem;

// A directory of its own for each test (removed at the end).
class SpectrumWeighting : public ::testing::Test {
protected:
    void SetUp() override {
        dir_ = fs::temp_directory_path() /
               ("flexloc_spectrum_" + std::to_string(::getpid()) + "_" +
                ::testing::UnitTest::GetInstance()->current_test_info()->name());
        fs::create_directories(dir_);
    }
    void TearDown() override { fs::remove_all(dir_); }

    void write(const std::string& name, const std::string& text) const { std::ofstream(dir_ / name) << text; }

    // The [weights] section of dir/case.toml (line 20) naming `file`, on the synthetic plant.
    WeightingSetup setup(const std::string& file, int order = 1, int zeros = 0, const std::string& unit = "rad/s") const {
        WeightingSetup s;
        s.parameters = ParameterSet("weights", {(dir_ / "case.toml").string(), 20, 1});
        s.parameters.set("spectrum", file, SourceLocation{(dir_ / "case.toml").string(), 22, 1});
        s.parameters.set("frequency_unit", unit);
        s.parameters.set("order", static_cast<long long>(order));
        s.parameters.set("numerator_order", static_cast<long long>(zeros));
        s.parameters.set("max_error_db", 3.0);
        s.parameters.set("error", TransferFunction{{1.0}, {1.0}});
        s.parameters.set("control", TransferFunction{{0.4}, {1.0}});
        s.parameters.set("sensor_noise", TransferFunction{{1e-3}, {1.0}});
        s.disturbances.emplace_back("disturbance[1]", SourceLocation{(dir_ / "case.toml").string(), 12, 1});
        s.disturbances.back().set("spectrum", std::string(""));  // the default: [weights]' spectrum
        s.start = test_support::synthetic_modal_plant((Vec(2) << 0.3, 0.7).finished(), false);
        s.config_path = (dir_ / "case.toml").string();
        return s;
    }

    // The ConfigError of creating the weighting from `s` (a failure when there is none).
    static ConfigError error_of(const WeightingSetup& s) {
        try {
            weightings::make_disturbance_spectrum_weighting(s);
        } catch (const ConfigError& e) {
            return e;
        }
        ADD_FAILURE() << "no ConfigError";
        return ConfigError({}, "", "", "");
    }

    fs::path dir_;
};

std::string fmt_entry(int i) { return "disturbance[" + std::to_string(i) + "]"; }

std::string number(double v) {
    std::ostringstream out;
    out << std::setprecision(17) << v;
    return out.str();
}

// |W(j w)|^2 of the thesis' W_dist = 10 / (0.03 s + 1) at 40 frequencies from 0.01 to 1000 Hz.
std::string thesis_spectrum_in_hertz() {
    std::string csv = "# W_dist = 10/(0.03 s + 1), Table 6.2\nfrequency_hz,psd\n";
    for (int k = 0; k < 40; ++k) {
        const double f = 0.01 * std::pow(1e5, k / 39.0), w = 2.0 * M_PI * f;
        csv += number(f) + ", " + number(100.0 / (1.0 + 0.03 * 0.03 * w * w)) + "\n";
    }
    return csv;
}

TEST_F(SpectrumWeighting, FitsTheFileRelativeToTheConfigAndWeightsTheDisturbanceWithIt) {
    write("psd.csv", thesis_spectrum_in_hertz());
    const auto w = weightings::make_disturbance_spectrum_weighting(setup("psd.csv", 1, 0, "Hz"));
    const SignalWeights sw = w->signal_weights();
    ASSERT_EQ(sw.disturbance.size(), 1u);
    ASSERT_EQ(sw.disturbance[0].den.size(), 2u);  // exact samples: the weight comes back to rounding
    EXPECT_NEAR(sw.disturbance[0].den[0], 0.03, 1e-12);
    EXPECT_NEAR(sw.disturbance[0].den[1], 1.0, 1e-12);
    EXPECT_NEAR(sw.disturbance[0].num[0], 10.0, 1e-10);
    EXPECT_EQ(sw.control.size(), 2u);
    EXPECT_EQ(sw.control[0].num, (std::vector<double>{0.4}));
    ASSERT_EQ(w->notes().size(), 2u);
    EXPECT_NE(w->notes()[0].find("40 samples"), std::string::npos) << w->notes()[0];
    EXPECT_NE(w->notes()[0].find("max error"), std::string::npos) << w->notes()[0];

    // The plant is the transfer-function plant of the fitted weight.
    const ModalPlant m = test_support::synthetic_modal_plant((Vec(2) << 0.45, 0.2).finished(), true);
    SignalWeights expected = test_support::synthetic_weights();
    expected.disturbance = sw.disturbance;
    EXPECT_EQ(w->generalized_plant(m).A.value, TransferFunctionWeighting(expected).generalized_plant(m).A.value);
}

TEST_F(SpectrumWeighting, ADisturbanceWithASpectrumOfItsOwnGetsItsOwnFit) {
    write("psd.csv", thesis_spectrum_in_hertz());
    std::string other = "omega,psd\n";  // |1 / (0.1 s + 1)|^2
    for (int k = 0; k < 30; ++k) {
        const double w = 0.01 * std::pow(1e5, k / 29.0);
        other += number(w) + "," + number(1.0 / (1.0 + 0.01 * w * w)) + "\n";
    }
    write("other.csv", other);
    WeightingSetup s = setup("psd.csv", 1, 0, "Hz");
    // Three disturbance channels; the second has a spectrum of its own. frequency_unit holds for
    // every file, so this one's column (written in rad/s) is read in Hz too: the fit is scaled.
    s.start.disturbance_input.value = Mat::Ones(s.start.modes(), 3);
    for (int i = 2; i <= 3; ++i) {
        s.disturbances.emplace_back(fmt_entry(i), SourceLocation{(dir_ / "case.toml").string(), 12 + 3 * i, 1});
        s.disturbances.back().set("spectrum", std::string(i == 2 ? "other.csv" : ""),
                                  SourceLocation{(dir_ / "case.toml").string(), 13 + 3 * i, 1});
    }
    const auto w = weightings::make_disturbance_spectrum_weighting(s);
    const SignalWeights sw = w->signal_weights();
    ASSERT_EQ(sw.disturbance.size(), 3u);
    EXPECT_EQ(sw.disturbance[0].den, sw.disturbance[2].den);  // the shared fit
    // other.csv read in Hz: |1 / (0.1 s / (2 pi) + 1)|^2, i.e. den = [0.1 / (2 pi), 1].
    ASSERT_EQ(sw.disturbance[1].den.size(), 2u);
    EXPECT_NEAR(sw.disturbance[1].den[0], 0.1 / (2.0 * M_PI), 1e-12);
    EXPECT_NEAR(sw.disturbance[1].num[0], 1.0, 1e-10);
    ASSERT_EQ(w->notes().size(), 4u);
    EXPECT_NE(w->notes()[0].find("W_dist (disturbance 1, 3) fitted to"), std::string::npos) << w->notes()[0];
    EXPECT_NE(w->notes()[2].find("W_dist (disturbance 2) fitted to"), std::string::npos) << w->notes()[2];

    // Without a spectrum in [weights], a disturbance without one of its own is a config error there.
    s.parameters.set("spectrum", std::string(""));
    const ConfigError e = error_of(s);
    EXPECT_EQ(e.key(), "disturbance[1].spectrum");
    EXPECT_NE(e.problem().find("no spectrum"), std::string::npos) << e.what();
    // A bad file of a disturbance is reported at that disturbance's key.
    s.parameters.set("spectrum", std::string("psd.csv"));
    s.disturbances[1].set("spectrum", std::string("missing.csv"), SourceLocation{(dir_ / "case.toml").string(), 19, 1});
    const ConfigError missing = error_of(s);
    EXPECT_EQ(missing.key(), "disturbance[2].spectrum");
    EXPECT_EQ(missing.where().line, 19);
}

TEST_F(SpectrumWeighting, AMissingFileIsAConfigErrorAtTheKey) {
    const ConfigError e = error_of(setup("nowhere.csv"));
    EXPECT_EQ(e.key(), "weights.spectrum");
    EXPECT_EQ(e.where().line, 22);  // the key's line in the config
    EXPECT_NE(e.problem().find((dir_ / "nowhere.csv").string()), std::string::npos) << e.what();
}

TEST_F(SpectrumWeighting, ABadLineIsAConfigErrorAtThatLineOfTheFile) {
    const std::string csv = (dir_ / "psd.csv").string();
    struct Case {
        std::string text;
        int line;
        std::string says;
    };
    for (const Case& c : {Case{"omega,psd\n1,2\n2,3\n# comment\n\n3,abc\n", 6, "'abc' is not a (finite) number"},
                          Case{"1,2\n2,-3\n", 2, "negative"},
                          Case{"1,2\n2,0\n", 2, "zero"},
                          Case{"1,2\n-2,3\n", 2, "negative"},
                          Case{"1,2\n2,3,4\n", 2, "3 fields"},
                          Case{"1,2\n1,3\n", 2, "does not increase"}}) {
        write("psd.csv", c.text);
        const ConfigError e = error_of(setup("psd.csv"));
        EXPECT_EQ(e.key(), "weights.spectrum") << c.text;
        EXPECT_EQ(e.where().file, csv) << c.text;
        EXPECT_EQ(e.where().line, c.line) << c.text;
        EXPECT_NE(e.problem().find(c.says), std::string::npos) << e.what();
    }
}

TEST_F(SpectrumWeighting, TooFewSamplesAnImproperOrderAndAPoorFitAreConfigErrors) {
    write("short.csv", "1,1\n2,0.5\n3,0.3\n");
    const ConfigError few = error_of(setup("short.csv", 2, 0));  // 3 unknowns: at least 4 samples
    EXPECT_EQ(few.key(), "weights.spectrum");
    EXPECT_NE(few.problem().find("needs at least 4"), std::string::npos) << few.what();

    write("psd.csv", thesis_spectrum_in_hertz());
    const ConfigError improper = error_of(setup("psd.csv", 1, 2, "Hz"));
    EXPECT_EQ(improper.key(), "weights.numerator_order");

    // The thesis spectrum with +-0.5 dB of ripple: the fit cannot follow the ripple, so it is
    // refused with max_error_db = 0.2 and accepted with the default 3 dB.
    std::string rippled = "omega,psd\n";
    for (int k = 0; k < 60; ++k) {
        const double w = 0.1 * std::pow(1e5, k / 59.0);
        rippled += number(w) + "," + number(100.0 / (1.0 + 0.0009 * w * w) * std::pow(10.0, 0.05 * std::sin(1.7 * k))) + "\n";
    }
    write("rippled.csv", rippled);
    WeightingSetup strict = setup("rippled.csv", 1, 0);
    strict.parameters.set("max_error_db", 0.2);
    const ConfigError poor = error_of(strict);
    EXPECT_EQ(poor.key(), "weights.spectrum");
    EXPECT_NE(poor.problem().find("more than max_error_db = 0.2"), std::string::npos) << poor.what();
    EXPECT_NO_THROW(weightings::make_disturbance_spectrum_weighting(setup("rippled.csv", 1, 0)));

    // A resonance (zeta = 0.05 at 30 rad/s) fitted with one pole: the linear least squares
    // cannot follow the peak, and its compromise is not even positive (N(0) < 0), which is
    // refused as such (README, "Refusals"); two poles fit it.
    std::string csv;
    for (int k = 0; k < 50; ++k) {
        const double w = 0.3 * std::pow(1e4, k / 49.0), r = w / 30.0;
        csv += number(w) + "," + number(1.0 / ((1 - r * r) * (1 - r * r) + 0.01 * r * r)) + "\n";
    }
    write("resonance.csv", csv);
    const ConfigError resonance = error_of(setup("resonance.csv", 1, 0));
    EXPECT_EQ(resonance.key(), "weights.spectrum");
    EXPECT_NE(resonance.problem().find("not positive"), std::string::npos) << resonance.what();
    EXPECT_NO_THROW(weightings::make_disturbance_spectrum_weighting(setup("resonance.csv", 2, 0)));
}

}  // namespace
