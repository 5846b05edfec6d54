// disturbance_spectrum in whole cases through the host: a spectrum sampled from the thesis'
// W_dist gives the J of configs/thesis/beam_6_1.toml, and the example case
// configs/disturbance_spectrum/beam_measured_psd.toml evaluates with a gradient that matches
// finite differences.
#include "flexloc/engine/config.hpp"
#include "flexloc/engine/pipeline.hpp"
#include "flexloc/engine/plugin_host.hpp"
#include "flexloc/testing/plugin_checks.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <regex>
#include <sstream>
#include <unistd.h>

namespace {

using namespace flexloc;
namespace fs = std::filesystem;

const engine::PluginHost& host() {
    static const engine::PluginHost h({std::string(FLEXLOC_BINARY_DIR) + "/lib/flexloc/plugins"});
    return h;
}

std::string read(const fs::path& file) {
    std::ifstream in(file);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
}

double J_at_start(const engine::Case& c) {
    EvaluationRequest request;
    request.gradient = false;
    return engine::evaluate(c, c.x0, request).evaluation.J;
}

TEST(SpectrumCase, TheThesisWeightSampledAsASpectrumGivesTheThesisJ) {
    const fs::path dir = fs::temp_directory_path() / ("flexloc_spectrum_case_" + std::to_string(::getpid()));
    fs::create_directories(dir);
    std::ofstream csv(dir / "thesis_psd.csv");
    csv << std::setprecision(17) << "omega,psd\n";
    for (int k = 0; k < 80; ++k) {
        const double w = 0.1 * std::pow(1e5, k / 79.0);
        csv << w << "," << 100.0 / (1.0 + 0.03 * 0.03 * w * w) << "\n";  // |10 / (0.03 j w + 1)|^2
    }
    csv.close();
    // beam_6_1.toml with the disturbance's weight taken out and [weights] naming the spectrum.
    const std::string thesis = std::string(FLEXLOC_SOURCE_DIR) + "/configs/thesis/beam_6_1.toml";
    std::string text = std::regex_replace(read(thesis), std::regex("\nweight = [^\n]*"), "");
    text = std::regex_replace(text, std::regex("\\[weights\\]\n"),
                              "[weights]\nplugin = \"disturbance_spectrum\"\nspectrum = \"thesis_psd.csv\"\norder = 1\n");
    const engine::Case fitted = engine::load_case(engine::Config::parse(text, (dir / "case.toml").string()), host());
    const engine::Case original = engine::load_case(engine::Config::load(thesis), host());
    fs::remove_all(dir);
    ASSERT_EQ(fitted.weighting_plugin, "disturbance_spectrum");
    ASSERT_EQ(original.weighting_plugin, "transfer_function");
    // The fit returns the weight to rounding (1e-12 relative), so J agrees far below any
    // physical meaning; 1e-9 leaves room for the coprime controller's own conditioning.
    EXPECT_NEAR(J_at_start(fitted) / J_at_start(original), 1.0, 1e-9);
}

TEST(SpectrumCase, TheExampleCaseEvaluatesAndItsGradientMatchesFiniteDifferences) {
    const engine::Config config =
        engine::Config::load(std::string(FLEXLOC_SOURCE_DIR) + "/configs/disturbance_spectrum/beam_measured_psd.toml");
    const engine::Case c = engine::load_case(config, host());
    ASSERT_EQ(c.weighting->notes().size(), 2u);
    EXPECT_NE(c.weighting->notes()[0].find("3 poles, 1 zeros"), std::string::npos) << c.weighting->notes()[0];
    ASSERT_EQ(c.weighting->signal_weights().disturbance.size(), 1u);
    EXPECT_EQ(c.weighting->signal_weights().disturbance[0].den.size(), 4u);  // 3 poles

    const flexloc::testing::DerivativeCheck check = flexloc::testing::check_evaluate_gradient(*c.structure, *c.weighting, *c.controller, c.x0);
    EXPECT_TRUE(check.passed) << check.report;
    EvaluationRequest request;
    const engine::PipelineResult r = engine::evaluate(c, c.x0, request);
    EXPECT_TRUE(std::isfinite(r.evaluation.J));
    EXPECT_GT(r.evaluation.J, 0.0);
    EXPECT_TRUE(r.evaluation.closed_loop_stable);
}

}  // namespace
