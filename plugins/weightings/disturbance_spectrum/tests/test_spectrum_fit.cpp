// The spectrum fit: known filters are recovered from their sampled |W(jw)|^2, a noisy spectrum is
// fitted to its noise level, and ratios that are not a power spectrum are refused.
#include "spectrum_fit.hpp"

#include "flexloc/errors.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace {

using namespace flexloc;
using weightings::fit_spectrum;
using weightings::power_gain;

std::vector<double> log_spaced(double from, double to, int count) {
    std::vector<double> w;
    for (int k = 0; k < count; ++k) w.push_back(from * std::pow(to / from, k / (count - 1.0)));
    return w;
}

std::vector<double> sampled(const TransferFunction& w, const std::vector<double>& omega) {
    std::vector<double> psd;
    for (double o : omega) psd.push_back(power_gain(w, o));
    return psd;
}

// Coefficients of `got` against `want` (both with den(0) = 1), relative to the largest of each.
void expect_same_filter(const TransferFunction& got, const TransferFunction& want, double tolerance) {
    ASSERT_EQ(got.num.size(), want.num.size());
    ASSERT_EQ(got.den.size(), want.den.size());
    for (const auto& [g, w] : {std::pair{&got.num, &want.num}, std::pair{&got.den, &want.den}}) {
        double largest = 0.0;
        for (double c : *w) largest = std::max(largest, std::abs(c));
        for (size_t i = 0; i < w->size(); ++i) EXPECT_NEAR((*g)[i], (*w)[i], tolerance * largest) << "coefficient " << i;
    }
}

TEST(SpectrumFit, RecoversASecondOrderLowPassFromItsSampledSpectrum) {
    // W = 3 w0^2 / (s^2 + 2 zeta w0 s + w0^2), w0 = 30 rad/s, zeta = 0.2, written with den(0) = 1.
    const double w0 = 30.0, zeta = 0.2;
    const TransferFunction truth{{3.0}, {1.0 / (w0 * w0), 2.0 * zeta / w0, 1.0}};
    const std::vector<double> omega = log_spaced(0.3, 3000.0, 120);
    const weightings::SpectrumFit fit = fit_spectrum(omega, sampled(truth, omega), 2, 0);
    expect_same_filter(fit.weight, truth, 1e-9);  // exact data in the model class: rounding only
    EXPECT_LT(fit.max_error_db, 1e-8);
    EXPECT_LT(fit.rms_error_db, fit.max_error_db + 1e-300);
}

TEST(SpectrumFit, RecoversTheThesisDisturbanceWeightAndAFilterWithAZero) {
    const TransferFunction thesis{{10.0}, {0.03, 1.0}};  // Table 6.2
    const std::vector<double> omega = log_spaced(0.1, 1e4, 60);
    expect_same_filter(fit_spectrum(omega, sampled(thesis, omega), 1, 0).weight, thesis, 1e-10);

    // W = 5 (s + 2) / ((s + 1)(s^2 + 0.6 s + 9)) = 5 (s + 2) / (s^3 + 1.6 s^2 + 9.6 s + 9), den(0) = 1.
    const TransferFunction zero_and_resonance{{5.0 / 9.0, 10.0 / 9.0}, {1.0 / 9.0, 1.6 / 9.0, 9.6 / 9.0, 1.0}};
    const std::vector<double> wide = log_spaced(0.01, 1000.0, 200);
    const weightings::SpectrumFit fit = fit_spectrum(wide, sampled(zero_and_resonance, wide), 3, 1);
    expect_same_filter(fit.weight, zero_and_resonance, 1e-8);
    EXPECT_LT(fit.max_error_db, 1e-7);
}

TEST(SpectrumFit, ANoisySpectrumIsFittedToItsNoiseLevel) {
    // +-0.5 dB of deterministic ripple on the low-pass: the fit stays within about the ripple
    // (it cannot follow it) and the resonance moves by a few per cent at most.
    const double w0 = 30.0, zeta = 0.2;
    const TransferFunction truth{{3.0}, {1.0 / (w0 * w0), 2.0 * zeta / w0, 1.0}};
    const std::vector<double> omega = log_spaced(0.3, 3000.0, 200);
    std::vector<double> psd = sampled(truth, omega);
    for (size_t k = 0; k < psd.size(); ++k) psd[k] *= std::pow(10.0, 0.05 * std::sin(1.7 * static_cast<double>(k)));
    const weightings::SpectrumFit fit = fit_spectrum(omega, psd, 2, 0);
    EXPECT_LT(fit.max_error_db, 0.75);
    EXPECT_GT(fit.max_error_db, 0.3);  // the ripple is there and cannot be fitted away
    const double w0_fit = 1.0 / std::sqrt(fit.weight.den[0]);
    EXPECT_NEAR(w0_fit, w0, 0.03 * w0);
    EXPECT_NEAR(fit.weight.num[0], 3.0, 0.1 * 3.0);
}

TEST(SpectrumFit, ARatioThatIsNotAPowerSpectrumIsRefused) {
    // 1 / (1 - w^2) is infinite at w = 1; (1 - w^2/4) / (1 + w^2) is negative beyond w = 2.
    try {
        weightings::spectral_factor({1.0}, {1.0, -1.0});
        FAIL() << "a spectrum with a pole on the real frequency axis was factored";
    } catch (const NumericalError& e) {
        EXPECT_EQ(e.condition(), "spectrum_fit_not_positive");
        EXPECT_NE(std::string(e.what()).find("w = 1 "), std::string::npos) << e.what();
        EXPECT_NE(std::string(e.what()).find("infinite"), std::string::npos) << e.what();
    }
    try {
        weightings::spectral_factor({1.0, -0.25}, {1.0, 1.0});
        FAIL() << "a spectrum that turns negative was factored";
    } catch (const NumericalError& e) {
        EXPECT_EQ(e.condition(), "spectrum_fit_not_positive");
        EXPECT_NE(std::string(e.what()).find("w = 2 "), std::string::npos) << e.what();
    }
    EXPECT_THROW(weightings::spectral_factor({-1.0}, {1.0, 1.0}), NumericalError);  // negative at w = 0
}

TEST(SpectrumFit, TheFactorIsStableMinimumPhaseAndMatchesTheRatio) {
    // N(u) = 4 + u (zero at s = -2), D(u) = 1 + 0.5 u + u^2 (complex u roots: a resonance).
    const TransferFunction w = weightings::spectral_factor({4.0, 1.0}, {1.0, 0.5, 1.0});
    for (double omega : {0.0, 0.3, 1.0, 2.5, 40.0}) {
        const double u = omega * omega;
        EXPECT_NEAR(power_gain(w, omega) / ((4.0 + u) / (1.0 + 0.5 * u + u * u)), 1.0, 1e-12) << "w = " << omega;
    }
    // Descending coefficients all positive: for degree <= 2, Hurwitz (stable / minimum phase).
    for (double c : w.den) EXPECT_GT(c, 0.0);
    for (double c : w.num) EXPECT_GT(c, 0.0);
}

}  // namespace
