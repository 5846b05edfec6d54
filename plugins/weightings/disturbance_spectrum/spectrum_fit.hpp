// Fitting a stable, minimum-phase rational filter W(s) to a sampled power spectrum:
// |W(j w)|^2 ~ PSD(w) (docs/weightings.md, this plugin's README).
//
// 1. The spectrum is modelled as a ratio of polynomials in u = w^2 (frequencies scaled by their
//    geometric mean): PSD(w) ~ N(u) / D(u), deg N = numerator_order, deg D = order, D(0) = 1.
//    The coefficients come from linear least squares on N(u_k) - PSD_k D(u_k) = 0, each row
//    divided by PSD_k D_prev(u_k) (Sanathanan-Koerner iterations), so that the residual is the
//    relative error of the fitted spectrum and every decade of the data counts alike.
// 2. Spectral factorization: the roots u_i of N and D give s^2 = -u_i; the left-half-plane root
//    of each pair is kept, so W is stable and minimum phase; its gain matches N(0)/D(0).
//    A root u_i on the positive real axis means a fitted spectrum that crosses zero or is
//    infinite at a real frequency: not a spectrum, refused.
#pragma once

#include "flexloc/parameters.hpp"

#include <vector>

namespace flexloc::weightings {

struct SpectrumFit {
    TransferFunction weight;       ///< W(s), den normalized to den(0) = 1
    double max_error_db = 0.0;     ///< max_k |10 log10(|W(j w_k)|^2 / PSD_k)|
    double max_error_omega = 0.0;  ///< where it is [rad/s]
    double rms_error_db = 0.0;
    int iterations = 0;            ///< least-squares passes
};

/// Fits W with `order` poles and `numerator_order` (<= order) zeros to PSD samples (omega in
/// rad/s, >= 0 and strictly increasing; psd > 0; at least order + numerator_order + 2 samples).
/// Throws NumericalError("spectrum_fit_not_positive") when the fitted spectrum is not positive
/// at every real frequency, ("spectrum_fit_failed") when the least squares has no solution.
SpectrumFit fit_spectrum(const std::vector<double>& omega, const std::vector<double>& psd, int order,
                         int numerator_order);

/// The stable, minimum-phase W(s) with |W(j w)|^2 = N(w^2) / D(w^2) (coefficients of N and D in
/// ascending powers of u = w^2; N(0) > 0, D(0) > 0). Throws NumericalError
/// ("spectrum_fit_not_positive") when N or D has a root on the positive real u axis (the ratio
/// is not a positive spectrum) or N(0), D(0) are not positive.
TransferFunction spectral_factor(const std::vector<double>& numerator_u, const std::vector<double>& denominator_u);

/// |W(j omega)|^2.
double power_gain(const TransferFunction& w, double omega);

}  // namespace flexloc::weightings
