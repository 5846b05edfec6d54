#include "mnrd.hpp"

#include "flexloc/errors.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <boost/math/quadrature/gauss.hpp>
#include <boost/math/quadrature/gauss_kronrod.hpp>
#include <boost/math/tools/minima.hpp>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <queue>

namespace flexloc::mnrd {

std::vector<ParameterSpec> parameter_specs() {
    ParameterSpec objective{"objective", ParamType::string, std::string("h2"), "",
                            "J = optimistic H2^2 (4.59) (\"h2\", Sec. 3.3 step 6) or optimistic H-inf value (4.58) (\"hinf\")"};
    objective.choices = {"h2", "hinf"};
    ParameterSpec wmin{"w_min", ParamType::real, 0.1, "rad/s", "start of the log grid for the peak search (4.58)", 0.0, {}, true};
    ParameterSpec wmax{"w_max", ParamType::real, 1e4, "rad/s", "end of the log grid for the peak search (4.58)", 0.0, {}, true};
    ParameterSpec points{"grid_points", ParamType::integer, 500LL, "", "log-spaced grid points (resonances are added)", 10.0, 1e6};
    ParameterSpec tol{"h2_tolerance", ParamType::real, 1e-10, "", "relative error target of the H2 integral (4.59)", 0.0, 1e-2, true};
    return {objective, wmin, wmax, points, tol};
}

Parameters read_parameters(const ParameterSet& set) {
    Parameters p;
    p.objective = set.string("objective") == "hinf" ? Objective::hinf : Objective::h2;
    p.w_min = set.real("w_min");
    p.w_max = set.real("w_max");
    p.grid_points = set.integer_as_int("grid_points");
    p.h2_tolerance = set.real("h2_tolerance");
    if (!(p.w_max > p.w_min)) throw set.error("w_max", "w_max must exceed w_min", "set w_max > w_min");
    return p;
}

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

OptimisticResponse::OptimisticResponse(const GeneralizedPlant& g, bool derivatives, Part part) : part_(part) {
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

CMat OptimisticResponse::at(double w, std::vector<CMat>* dT) const {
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

Value optimistic_hinf(const OptimisticResponse& T, const Parameters& p, bool gradient) {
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

Value singular_value_at(const OptimisticResponse& T, double w, bool gradient) {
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

namespace {

// The integrand vector [||T||_F^2, 2 Re tr(T* dT_1), ...] at w.
Vec integrand(const OptimisticResponse& T, double w, bool gradient) {
    std::vector<CMat> dT;
    const CMat t = T.at(w, gradient ? &dT : nullptr);
    Vec f(1 + (gradient ? T.design_size() : 0));
    f[0] = t.squaredNorm();
    if (gradient)
        for (int k = 0; k < T.design_size(); ++k) f[1 + k] = 2.0 * (t.conjugate().cwiseProduct(dT[k])).sum().real();
    return f;
}

// How a panel's variable t maps to the frequency w (|dw/dt| multiplies the integrand). Near a
// lightly damped pole lambda = -h + j c the integrand is, to leading order, the Lorentzian
// |R|^2 / ((w - c)^2 + h^2) plus its products with the smooth rest, so:
// - resonance: w = c + h tan(t) on |w - c| <= reach h makes the Lorentzian constant and the
//   dispersive cross term sin(t) cos(t), smooth in t;
// - above / below: w = c +- h e^t beyond that turns its tail into a decaying exponential,
//   analytic in a strip of half-width pi/2 around the real t axis;
// - linear: w = t (from w = 0 up to the first resonance's tail); log: w = e^t (from the last
//   tail to the start of the far tail); tail: w = c / t on (0, 1].
enum class Map { linear, log, resonance, above, below, tail };
struct Panel {
    Map map = Map::linear;
    double c = 0.0, h = 0.0;  // centre and half-width (resonance, above, below); start (tail)
    double frequency(double t, double& jacobian) const {
        switch (map) {
            case Map::linear: jacobian = 1.0; return t;
            case Map::log: { const double w = std::exp(t); jacobian = w; return w; }
            case Map::resonance: { const double q = std::tan(t); jacobian = h * (1.0 + q * q); return c + h * q; }
            case Map::above: { const double e = h * std::exp(t); jacobian = e; return c + e; }
            case Map::below: { const double e = h * std::exp(t); jacobian = e; return c - e; }
            case Map::tail: jacobian = c / (t * t); return c / t;
        }
        return t;
    }
    /// The t of frequency w (inverse of `frequency`; not for resonance panels).
    double variable(double w) const {
        switch (map) {
            case Map::linear: return w;
            case Map::log: return std::log(w);
            case Map::above: return std::log((w - c) / h);
            case Map::below: return std::log((c - w) / h);
            case Map::resonance: return std::atan((w - c) / h);
            case Map::tail: return c / w;
        }
        return w;
    }
};

struct Segment {
    Panel panel;
    double a = 0.0, b = 0.0;  // in the panel's variable, a < b
    Vec kronrod;
    Vec difference;  // |Kronrod - Gauss| per component
    double error = 0.0;
    bool operator<(const Segment& o) const { return error < o.error; }
};

// The initial panels of the H2 integral, placed from the modal data: each lightly damped
// resonance (or cluster of them, e.g. the repeated pairs of a square plate) gets two resonance
// panels over +-reach half-widths, then its tails (above / below) reach half-way to the next
// cluster. Below the first cluster's tail a linear panel starts at w = 0; above the last one a
// log panel runs to the far tail. Real poles and heavily damped pairs split the panel they are in.
std::vector<Segment> initial_panels(const OptimisticResponse& T) {
    struct Cluster {
        double lo, hi;  // min (w_r - d), max (w_r + d) over its members
        double c() const { return 0.5 * (lo + hi); }
        double h() const { return 0.5 * (hi - lo); }
    };
    std::vector<Cluster> clusters;
    std::vector<double> corners = T.corners();
    for (const auto& [w, d] : T.resonances()) {  // sorted by w
        if (!(d < 0.05 * w)) {                   // heavily damped (a weight's pair): a breakpoint only
            corners.push_back(std::hypot(w, d));
            continue;
        }
        // Peaks closer than two widths overlap: one cluster over their span.
        if (!clusters.empty() && (w - d) - clusters.back().hi < 2.0 * std::max(d, clusters.back().h())) {
            clusters.back().lo = std::min(clusters.back().lo, w - d);
            clusters.back().hi = std::max(clusters.back().hi, w + d);
        } else {
            clusters.push_back({w - d, w + d});
        }
    }
    constexpr double reach = 3.0;  // half-widths covered by the resonance panels
    std::vector<Segment> panels;
    auto add = [&](const Panel& panel, double w_from, double w_to) {  // w_from < w_to, split at corners
        std::vector<double> cuts{w_from, w_to};
        for (double w : corners)
            if (w > w_from && w < w_to) cuts.push_back(w);
        std::sort(cuts.begin(), cuts.end());
        for (size_t j = 0; j + 1 < cuts.size(); ++j) {
            Segment s;
            s.panel = panel;
            s.a = panel.variable(cuts[j]);
            s.b = panel.variable(cuts[j + 1]);
            if (s.a > s.b) std::swap(s.a, s.b);
            if (s.b > s.a) panels.push_back(s);
        }
    };
    double w_last = 0.0;  // where the panels so far end
    for (size_t i = 0; i < clusters.size(); ++i) {
        const double c = clusters[i].c(), h = clusters[i].h();
        const double below_end = i == 0 ? 0.5 * c : 0.5 * (clusters[i - 1].c() + c);
        const double above_end = i + 1 == clusters.size() ? 2.0 * c : 0.5 * (c + clusters[i + 1].c());
        const double kl = std::min(reach, 0.5 * (c - below_end) / h), kr = std::min(reach, 0.5 * (above_end - c) / h);
        if (i == 0) {
            // w = 0 .. below_end: linear near 0, then log (a sensor zero at s = 0 with tiny
            // noise puts a feature ~1e-5 wide at w = 0).
            const double w_floor = 1e-6 * below_end;
            add(Panel{Map::linear, 0.0, 0.0}, 0.0, w_floor);
            add(Panel{Map::log, 0.0, 0.0}, w_floor, below_end);
        }
        add(Panel{Map::below, c, h}, below_end, c - kl * h);
        Segment left, right;
        left.panel = right.panel = Panel{Map::resonance, c, h};
        left.a = -std::atan(kl);
        right.b = std::atan(kr);
        panels.push_back(left);
        panels.push_back(right);
        add(Panel{Map::above, c, h}, c + kr * h, above_end);
        w_last = above_end;
    }
    double w_top = std::max(1.0, w_last);
    for (double w : corners) w_top = std::max(w_top, w);
    const double w_tail = 2.0 * w_top;
    if (w_last > 0.0) add(Panel{Map::log, 0.0, 0.0}, w_last, w_tail);
    else add(Panel{Map::linear, 0.0, 0.0}, 0.0, w_tail);
    Segment tail;
    tail.panel = Panel{Map::tail, w_tail, 0.0};
    tail.a = 0.0;
    tail.b = 1.0;
    panels.push_back(tail);
    return panels;
}

}  // namespace

Value optimistic_h2sq(const OptimisticResponse& T, const Parameters& p, bool gradient) {
    using GK = boost::math::quadrature::gauss_kronrod<double, 31>;
    using G15 = boost::math::quadrature::gauss<double, 15>;
    const auto& x = GK::abscissa();
    const auto& wk = GK::weights();
    const auto& wg = G15::weights();
    Value out;
    auto rule = [&](Segment& s) {
        const double c = 0.5 * (s.a + s.b), h = 0.5 * (s.b - s.a);
        auto f = [&](double t) {
            ++out.evaluations;
            double jacobian = 1.0;
            const double w = s.panel.frequency(t, jacobian);
            return Vec(integrand(T, w, gradient) * jacobian);
        };
        const Vec f0 = f(c);
        Vec K = wk[0] * f0, G = wg[0] * f0;
        for (size_t i = 1; i < x.size(); ++i) {
            const Vec fs = f(c + h * x[i]) + f(c - h * x[i]);
            K += wk[i] * fs;
            if (i % 2 == 0) G += wg[i / 2] * fs;  // the 15-point Gauss nodes are the even ones
        }
        s.kronrod = h * K;
        s.difference = h * (K - G).cwiseAbs();
    };
    std::vector<Segment> first = initial_panels(T);
    for (Segment& s : first) rule(s);
    Vec total = Vec::Zero(first.front().kronrod.size());
    for (const Segment& s : first) total += s.kronrod;
    // Each component's error is measured relative to its own integral (the gradient entries may
    // differ from J by orders of magnitude), floored at 1e-6 of J for components near zero.
    Vec scale = total.cwiseAbs().cwiseMax(1e-6 * std::abs(total[0])).cwiseMax(1e-300);
    auto error_of = [&](const Segment& s) { return s.difference.cwiseQuotient(scale).maxCoeff(); };
    std::priority_queue<Segment> queue;
    double error = 0.0;
    for (Segment& s : first) {
        s.error = error_of(s);
        error += s.error;
        queue.push(s);
    }
    // Global adaptivity (QUADPACK qag style): bisect the worst segment (in its own variable)
    // until the summed relative error estimate is below the tolerance.
    int splits = 0;
    while (error > p.h2_tolerance && splits < 5000) {
        const Segment worst = queue.top();
        queue.pop();
        total -= worst.kronrod;
        error -= worst.error;
        const double m = 0.5 * (worst.a + worst.b);
        for (const auto& [a, b] : {std::pair{worst.a, m}, std::pair{m, worst.b}}) {
            Segment s;
            s.panel = worst.panel;
            s.a = a;
            s.b = b;
            rule(s);
            s.error = error_of(s);
            total += s.kronrod;
            error += s.error;
            queue.push(s);
        }
        ++splits;
    }
    if (error > 10.0 * p.h2_tolerance)
        throw NumericalError("mnrd_quadrature", fmt::format("MNRD H2 integral did not converge: relative error estimate "
                                                            "{:.3g} for integral {:.6g} after {} splits", error, total[0], splits));
    out.value = total[0] / M_PI;  // (4.59): (1/2pi) int_-inf^inf = (1/pi) int_0^inf (real system)
    if (gradient) out.gradient = total.tail(T.design_size()) / M_PI;
    return out;
}

Evaluation evaluate(const GeneralizedPlant& plant, const Parameters& p, const EvaluationRequest& request) {
    const bool gradient = request.gradient && plant.design_size() > 0;
    const OptimisticResponse T(plant, gradient);
    const bool want_h2 = p.objective == Objective::h2;
    Evaluation ev;
    // Both values are reported; only the objective's gradient is computed.
    const Value hinf = optimistic_hinf(T, p, gradient && !want_h2);
    const Value h2 = optimistic_h2sq(T, p, gradient && want_h2);
    const Value& J = want_h2 ? h2 : hinf;
    ev.J = J.value;
    if (request.gradient) ev.gradient = gradient ? J.gradient : Vec::Zero(plant.design_size());
    ev.closed_loop_stable = true;  // no controller is designed
    ev.stability_margin = 0.0;
    ev.scalars["mnrd_hinf"] = hinf.value;
    ev.scalars["mnrd_hinf_frequency"] = hinf.frequency;
    ev.scalars["mnrd_h2sq"] = h2.value;
    ev.scalars["mnrd_evaluations"] = hinf.evaluations + h2.evaluations;
    return ev;
}

}  // namespace flexloc::mnrd
