#include "spectrum_fit.hpp"

#include "flexloc/errors.hpp"
#include "flexloc/types.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <complex>

namespace flexloc::weightings {

namespace {

using cd = std::complex<double>;

// Without leading (highest-power) coefficients that are zero next to the largest one: a fitted
// coefficient at rounding level would put a root (and a pole of W) far beyond the data.
std::vector<double> trimmed_ascending(std::vector<double> c) {
    double largest = 0.0;
    for (double v : c) largest = std::max(largest, std::abs(v));
    while (c.size() > 1 && std::abs(c.back()) <= 1e-12 * largest) c.pop_back();
    return c;
}

// Roots of sum_k c[k] u^k (c.back() != 0): eigenvalues of the companion matrix.
std::vector<cd> roots_of(const std::vector<double>& c) {
    const int n = static_cast<int>(c.size()) - 1;
    if (n <= 0) return {};
    Mat companion = Mat::Zero(n, n);
    for (int j = 0; j < n; ++j) companion(0, j) = -c[static_cast<size_t>(n - 1 - j)] / c.back();
    for (int i = 1; i < n; ++i) companion(i, i - 1) = 1.0;
    const Eigen::EigenSolver<Mat> es(companion, false);
    return std::vector<cd>(es.eigenvalues().data(), es.eigenvalues().data() + n);
}

// Descending coefficients of prod (s - r) (real, as the roots come in conjugate pairs).
std::vector<double> monic_from_roots(const std::vector<cd>& roots) {
    std::vector<cd> p{1.0};
    for (const cd& r : roots) {
        p.push_back(0.0);
        for (size_t i = p.size() - 1; i > 0; --i) p[i] -= r * p[i - 1];
    }
    std::vector<double> out;
    for (const cd& v : p) out.push_back(v.real());
    return out;
}

cd horner(const std::vector<double>& descending, cd s) {
    cd v = 0.0;
    for (double c : descending) v = v * s + c;
    return v;
}

// The left-half-plane roots s of p(-s^2) for the roots u of p (one per u): s^2 = -u.
std::vector<cd> left_half_plane_factor(const std::vector<double>& ascending_u, const char* what) {
    std::vector<cd> out;
    for (const cd& u : roots_of(ascending_u)) {
        if (u.real() >= 0.0 && std::abs(u.imag()) <= 1e-8 * std::abs(u))
            throw NumericalError("spectrum_fit_not_positive",
                                 fmt::format("the fitted spectrum's {} vanishes at w = {:.6g} (w^2 = {:.6g}), so the fit "
                                             "is {} there: not a power spectrum",
                                             what, std::sqrt(u.real()), u.real(),
                                             std::string(what) == "numerator" ? "zero or negative" : "infinite"));
        out.push_back(-std::sqrt(-u));  // the principal root has Re >= 0; Re > 0 here
    }
    return out;
}

}  // namespace

double power_gain(const TransferFunction& w, double omega) {
    return std::norm(horner(w.num, cd(0.0, omega)) / horner(w.den, cd(0.0, omega)));
}

TransferFunction spectral_factor(const std::vector<double>& numerator_u, const std::vector<double>& denominator_u) {
    const std::vector<double> N = trimmed_ascending(numerator_u), D = trimmed_ascending(denominator_u);
    if (!(N.front() > 0.0) || !(D.front() > 0.0))
        throw NumericalError("spectrum_fit_not_positive",
                             fmt::format("the fitted spectrum at w = 0 is {:.6g} / {:.6g}: not positive", N.front(),
                                         D.front()));
    const std::vector<cd> zeros = left_half_plane_factor(N, "numerator");
    const std::vector<cd> poles = left_half_plane_factor(D, "denominator");
    TransferFunction w{monic_from_roots(zeros), monic_from_roots(poles)};
    // Gain and normalization: den(0) = 1 and |W(0)|^2 = N(0) / D(0).
    const double den0 = w.den.back(), num0 = w.num.back();  // products of -root: positive
    for (double& c : w.den) c /= den0;
    for (double& c : w.num) c *= std::sqrt(N.front() / D.front()) / num0;
    return w;
}

SpectrumFit fit_spectrum(const std::vector<double>& omega, const std::vector<double>& psd, int order,
                         int numerator_order) {
    const int K = static_cast<int>(omega.size());
    const int m = numerator_order, n = order, unknowns = m + 1 + n;
    if (K != static_cast<int>(psd.size()) || order < 1 || m < 0 || m > n || K < unknowns + 1)
        throw NumericalError("spectrum_fit_failed",
                             fmt::format("a fit with {} poles and {} zeros needs at least {} samples, got {}", n, m,
                                         unknowns + 1, K));
    // Scales: frequency by the geometric mean of the positive ones, PSD by its geometric mean.
    double log_omega = 0.0, log_psd = 0.0;
    int positive = 0;
    for (int k = 0; k < K; ++k) {
        if (omega[k] > 0.0) log_omega += std::log(omega[k]), ++positive;
        log_psd += std::log(psd[k]);
    }
    const double omega_ref = positive > 0 ? std::exp(log_omega / positive) : 1.0;
    const double psd_ref = std::exp(log_psd / K);
    Vec u(K), p(K);
    for (int k = 0; k < K; ++k) {
        u[k] = (omega[k] / omega_ref) * (omega[k] / omega_ref);
        p[k] = psd[k] / psd_ref;
    }

    // Sanathanan-Koerner: rows of N(u) - p D(u) = 0 divided by p D_prev(u); theta = [N; D_1..n].
    // The first D_prev is (1 + u)^n, poles at the scaled frequency 1: with D_prev = 1 (Levy's
    // method) the rows at high frequency, where D is largest, would decide the first fit alone,
    // and on noisy data the iterations then settle on a poor fit.
    Vec d_prev = (Vec::Ones(K) + u).array().pow(n).matrix(), theta;
    SpectrumFit fit;
    for (fit.iterations = 1; fit.iterations <= 50; ++fit.iterations) {
        Mat A(K, unknowns);
        Vec b(K);
        for (int k = 0; k < K; ++k) {
            const double row = 1.0 / (p[k] * std::abs(d_prev[k]));
            for (int j = 0; j <= m; ++j) A(k, j) = row * std::pow(u[k], j);
            for (int i = 1; i <= n; ++i) A(k, m + i) = -row * p[k] * std::pow(u[k], i);
            b[k] = row * p[k];
        }
        Vec scale = A.colwise().norm().transpose();
        for (int j = 0; j < unknowns; ++j)
            if (!(scale[j] > 0.0)) scale[j] = 1.0;
        theta = (A * scale.cwiseInverse().asDiagonal()).colPivHouseholderQr().solve(b).cwiseQuotient(scale);
        if (!theta.allFinite())
            throw NumericalError("spectrum_fit_failed", "the least-squares fit of the spectrum has no finite solution");
        Vec d_new = Vec::Ones(K);
        for (int k = 0; k < K; ++k)
            for (int i = 1; i <= n; ++i) d_new[k] += theta[m + i] * std::pow(u[k], i);
        const double change = ((d_new - d_prev).cwiseAbs().array() / d_new.cwiseAbs().array()).maxCoeff();
        d_prev = d_new;
        if (change < 1e-12) break;
    }
    fit.iterations = std::min(fit.iterations, 50);
    std::vector<double> N(theta.data(), theta.data() + m + 1), D{1.0};
    for (int i = 1; i <= n; ++i) D.push_back(theta[m + i]);
    const TransferFunction scaled = spectral_factor(N, D);

    // Back to rad/s and the PSD's scale: W(s) = sqrt(psd_ref) W_scaled(s / omega_ref).
    fit.weight = scaled;
    for (auto* poly : {&fit.weight.num, &fit.weight.den})
        for (size_t i = 0; i < poly->size(); ++i)
            (*poly)[i] /= std::pow(omega_ref, static_cast<double>(poly->size() - 1 - i));
    for (double& c : fit.weight.num) c *= std::sqrt(psd_ref);

    double sum = 0.0;
    for (int k = 0; k < K; ++k) {
        const double error_db = 10.0 * std::log10(power_gain(fit.weight, omega[k]) / psd[k]);
        sum += error_db * error_db;
        if (std::abs(error_db) > fit.max_error_db || std::isnan(error_db)) {  // a NaN stays
            fit.max_error_db = std::abs(error_db);
            fit.max_error_omega = omega[k];
        }
    }
    fit.rms_error_db = std::sqrt(sum / K);
    return fit;
}

}  // namespace flexloc::weightings
