#include "frequency_response.hpp"

#include "flexloc/errors.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <Eigen/SVD>
#include <boost/math/tools/minima.hpp>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdint>
#include <limits>

namespace flexloc::frequency_response {

namespace {

using cd = std::complex<double>;

// Orthogonal projector onto range(P) (P tall, full column rank) and P^+ = R^-1 Q*, from a thin QR
// (no normal equations: with a sensor-noise weight of 1e-5 P21 P21* is nearly singular).
struct Projector {
    CMat Pi, pinv;
};
Projector projector(const CMat& P) {
    const Eigen::HouseholderQR<CMat> qr(P);
    const int m = static_cast<int>(P.cols());
    const CMat Q = qr.householderQ() * CMat::Identity(P.rows(), m);
    const CMat R = qr.matrixQR().topLeftCorner(m, m).triangularView<Eigen::Upper>();
    Projector pr;
    pr.Pi = Q * Q.adjoint();
    pr.pinv = R.triangularView<Eigen::Upper>().solve(Q.adjoint());
    return pr;
}
// d(P P^+) = (I - Pi) dP P^+ + (P^+)* dP* (I - Pi).
CMat d_projector(const Projector& pr, const CMat& dP) {
    const CMat I = CMat::Identity(pr.Pi.rows(), pr.Pi.cols());
    const CMat a = (I - pr.Pi) * dP * pr.pinv;
    return a + a.adjoint();
}

CMat complex_of(const Mat& m) { return m.cast<cd>(); }

}  // namespace

PlantResponse::PlantResponse(const GeneralizedPlant& g, bool derivatives, Part part) : part_(part) {
    const Mat& A = g.A.value;
    const int n = g.states();
    const Eigen::EigenSolver<Mat> es(A);
    if (es.info() != Eigen::Success) throw NumericalError("mnrd_eigen_failed", "MNRD: eigen-decomposition of A failed");
    lambda_ = es.eigenvalues();
    const CMat V = es.eigenvectors();
    const Eigen::PartialPivLU<CMat> Vlu(V);
    const double cond = 1.0 / std::max(1e-300, Vlu.rcond());
    if (!(cond < 1e12))
        throw NumericalError("mnrd_defective_a", fmt::format("MNRD: A is (nearly) defective, eigenvector condition {:.3g}", cond));
    C1V_ = complex_of(g.C1.value) * V;
    C2V_ = complex_of(g.C2.value) * V;
    G1_ = Vlu.solve(complex_of(g.B1.value));
    G2_ = Vlu.solve(complex_of(g.B2.value));
    D11_ = complex_of(g.D11.value);
    D12_ = complex_of(g.D12.value);
    D21_ = complex_of(g.D21.value);
    for (int i = 0; i < n; ++i) {
        const cd l = lambda_[i];
        if (!(l.real() < 0.0))
            throw NumericalError("mnrd_unstable_plant", fmt::format("MNRD: the generalized plant has a pole {}+{}j with Re >= 0", l.real(), l.imag()));
        if (l.imag() > 0.0) resonances_.push_back({l.imag(), -l.real()});
        else if (l.imag() == 0.0) corners_.push_back(-l.real());
    }
    std::sort(resonances_.begin(), resonances_.end());
    if (!derivatives) return;
    nd_ = g.design_size();
    // A derivative that is exactly zero (A, B1, C1 of a point-actuator plant do not depend on
    // the positions; the weights never do) stays an empty matrix and costs nothing per frequency.
    auto or_empty = [](const Mat& d, auto&& make) { return d.size() == 0 || d.isZero(0.0) ? CMat() : make(complex_of(d)); };
    for (int k = 0; k < nd_; ++k) {
        dC1V_.push_back(or_empty(g.C1.d[k], [&](const CMat& d) -> CMat { return d * V; }));
        dC2V_.push_back(or_empty(g.C2.d[k], [&](const CMat& d) -> CMat { return d * V; }));
        E_.push_back(or_empty(g.A.d[k], [&](const CMat& d) -> CMat { return Vlu.solve(CMat(d * V)); }));
        dG1_.push_back(or_empty(g.B1.d[k], [&](const CMat& d) -> CMat { return Vlu.solve(d); }));
        dG2_.push_back(or_empty(g.B2.d[k], [&](const CMat& d) -> CMat { return Vlu.solve(d); }));
        dD11_.push_back(or_empty(g.D11.d[k], [](const CMat& d) -> CMat { return d; }));
        dD12_.push_back(or_empty(g.D12.d[k], [](const CMat& d) -> CMat { return d; }));
        dD21_.push_back(or_empty(g.D21.d[k], [](const CMat& d) -> CMat { return d; }));
    }
}

namespace {

// D (E DG + dG) = d[(sI - A)^-1 B] in eigen-coordinates; empty (zero) when E and dG are.
CMat d_resolvent_times(const Eigen::VectorXcd& D, const CMat& E, const CMat& DG, const CMat& dG) {
    if (E.size() == 0 && dG.size() == 0) return CMat();
    CMat r = E.size() ? CMat(E * DG) : CMat::Zero(DG.rows(), DG.cols());
    if (dG.size()) r += dG;
    return D.asDiagonal() * r;
}
// dC V DG + C V dDG + dD, skipping the empty (zero) terms.
CMat d_transfer(const CMat& dCV, const CMat& DG, const CMat& CV, const CMat& dDG, const CMat& dD) {
    CMat r = dD.size() ? dD : CMat::Zero(CV.rows(), DG.cols());
    if (dCV.size()) r += dCV * DG;
    if (dDG.size()) r += CV * dDG;
    return r;
}

}  // namespace

CMat PlantResponse::at(double w, std::vector<CMat>* dT) const {
    // (jw I - A)^-1 = V D V^-1 with D = diag(1 / (jw - lambda)).
    const cd s(0.0, w);
    const Eigen::VectorXcd D = (s - lambda_.array()).inverse().matrix();
    const CMat DG1 = D.asDiagonal() * G1_, DG2 = D.asDiagonal() * G2_;
    const CMat P11 = C1V_ * DG1 + D11_;
    const CMat P12 = C1V_ * DG2 + D12_;
    const CMat P21 = C2V_ * DG1 + D21_;
    const bool x_side = part_ != Part::full_control, y_side = part_ != Part::full_information;
    const Projector pr12 = x_side ? projector(P12) : Projector{};
    const Projector pr21 = y_side ? projector(P21.adjoint()) : Projector{};  // P21^+ P21 = projector onto range(P21*)
    // T = P11 - Pi12 P11 Pi21 with Pi21 = I (full information) or Pi12 = I (full control).
    const CMat P11Pi21 = y_side ? CMat(P11 * pr21.Pi) : P11;
    const CMat T = x_side ? CMat(P11 - pr12.Pi * P11Pi21) : CMat(P11 - P11Pi21);
    if (dT) {
        dT->clear();
        for (int k = 0; k < nd_; ++k) {
            // d[(sI - A)^-1 B] = (sI - A)^-1 (dA (sI - A)^-1 B + dB), in eigen-coordinates.
            const CMat dDG1 = d_resolvent_times(D, E_[k], DG1, dG1_[k]);
            const CMat dP11 = d_transfer(dC1V_[k], DG1, C1V_, dDG1, dD11_[k]);
            CMat dP11Pi21 = dP11;
            if (y_side) {
                const CMat dP21 = d_transfer(dC2V_[k], DG1, C2V_, dDG1, dD21_[k]);
                dP11Pi21 = dP11 * pr21.Pi + P11 * d_projector(pr21, dP21.adjoint());
            }
            if (!x_side) {
                dT->push_back(dP11 - dP11Pi21);
                continue;
            }
            const CMat dDG2 = d_resolvent_times(D, E_[k], DG2, dG2_[k]);
            const CMat dP12 = d_transfer(dC1V_[k], DG2, C1V_, dDG2, dD12_[k]);
            dT->push_back(dP11 - d_projector(pr12, dP12) * P11Pi21 - pr12.Pi * dP11Pi21);
        }
    }
    return T;
}

namespace {

struct Sample {
    double sigma = 0.0;
    Eigen::VectorXcd u, v;
};
Sample top_singular(const CMat& T) {
    const Eigen::JacobiSVD<CMat> svd(T, Eigen::ComputeThinU | Eigen::ComputeThinV);
    Sample s;
    s.sigma = svd.singularValues().size() ? svd.singularValues()[0] : 0.0;
    if (svd.singularValues().size()) {
        s.u = svd.matrixU().col(0);
        s.v = svd.matrixV().col(0);
    }
    return s;
}

}  // namespace

Value peak(const PlantResponse& T, const PeakGrid& p, bool gradient) {
    // Samples: a log grid for broad maxima, and every pole seeded: each resonance w at
    // w + k d (d its half-width zeta w; the peaks are 2 d wide, far too narrow for any practical
    // log grid) and each real pole's corner.
    std::vector<double> grid;
    const int N = p.grid_points;
    for (int i = 0; i < N; ++i) grid.push_back(p.w_min * std::pow(p.w_max / p.w_min, static_cast<double>(i) / (N - 1)));
    for (const auto& [w, d] : T.resonances())
        for (double k : {0.0, -1.0, 1.0, -2.0, 2.0, -4.0, 4.0})
            if (w + k * d > 0.0) grid.push_back(w + k * d);
    for (double w : T.corners()) grid.push_back(w);
    std::sort(grid.begin(), grid.end());
    grid.erase(std::unique(grid.begin(), grid.end()), grid.end());
    Value out;
    auto sigma = [&](double w) { ++out.evaluations; return top_singular(T.at(w, nullptr)).sigma; };
    std::vector<double> samples(grid.size());
    double best_sample = -1.0;
    for (size_t i = 0; i < grid.size(); ++i) {
        samples[i] = sigma(grid[i]);
        best_sample = std::max(best_sample, samples[i]);
    }
    // Local maxima of the samples, highest first. Each is refined between its neighbours by
    // Brent's method in the variable t = (w - w_left) / (w_right - w_left), so that its
    // tolerance (sqrt(eps) in t) is relative to the peak's width, not to w: the peak value is
    // then exact to roundoff and a smooth function of x. A sampled local maximum within a
    // factor peak_ratio of the best one can hide the global peak between its neighbours (a
    // resonance sampled at +-1 half-width is at least 0.89 of its peak); lower ones cannot.
    constexpr double peak_ratio = 0.7;
    constexpr size_t max_refined = 8;
    std::vector<size_t> maxima;
    for (size_t i = 0; i < grid.size(); ++i)
        if ((i == 0 || samples[i] >= samples[i - 1]) && (i + 1 == grid.size() || samples[i] >= samples[i + 1]) &&
            samples[i] >= peak_ratio * best_sample)
            maxima.push_back(i);
    std::sort(maxima.begin(), maxima.end(), [&](size_t a, size_t b) { return samples[a] > samples[b]; });
    if (maxima.size() > max_refined) maxima.resize(max_refined);
    double best_sigma = -1.0, w_best = 0.0;
    for (size_t i : maxima) {
        if (samples[i] > best_sigma) { best_sigma = samples[i]; w_best = grid[i]; }
        const double a = i > 0 ? grid[i - 1] : grid[i] * 0.5;
        const double b = i + 1 < grid.size() ? grid[i + 1] : grid[i] * 2.0;
        std::uintmax_t iterations = 100;
        const auto [t, f] = boost::math::tools::brent_find_minima([&](double t) { return -sigma(a + t * (b - a)); }, 0.0, 1.0,
                                                                  std::numeric_limits<double>::digits, iterations);
        if (-f > best_sigma) { best_sigma = -f; w_best = a + t * (b - a); }
    }
    out.value = best_sigma;
    out.frequency = w_best;
    // A simple top singular value moves by Re(u* dT v); the peak frequency's own movement does
    // not change it to first order (dsigma/dw = 0 at the maximum).
    if (gradient) out.gradient = singular_value_at(T, w_best, true).gradient;
    return out;
}

Value singular_value_at(const PlantResponse& T, double w, bool gradient) {
    std::vector<CMat> dT;
    const Sample s = top_singular(T.at(w, gradient ? &dT : nullptr));
    Value out;
    out.value = s.sigma;
    out.frequency = w;
    out.evaluations = 1;
    if (gradient) {
        out.gradient.resize(T.design_size());
        for (int k = 0; k < T.design_size(); ++k) out.gradient[k] = (s.u.adjoint() * dT[k] * s.v)(0, 0).real();
    }
    return out;
}

}  // namespace flexloc::frequency_response
