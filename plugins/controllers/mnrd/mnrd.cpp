#include "mnrd.hpp"

#include "flexloc/errors.hpp"

#include <boost/math/quadrature/gauss.hpp>
#include <boost/math/quadrature/gauss_kronrod.hpp>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <queue>

namespace flexloc::mnrd {

Options<Parameters> options() {
    Options<Parameters> o;
    o.choice("objective", &Parameters::objective, {{"h2", Objective::h2}, {"hinf", Objective::hinf}},
             "J = optimistic H2^2 (4.59) (\"h2\", Sec. 3.3 step 6) or optimistic H-inf value (4.58) (\"hinf\")");
    o.real("w_min", &Parameters::w_min, "rad/s", "start of the log grid for the peak search (4.58)").above(0.0);
    o.real("w_max", &Parameters::w_max, "rad/s", "end of the log grid for the peak search (4.58)").above(0.0);
    o.integer("grid_points", &Parameters::grid_points, "log-spaced grid points (resonances are added)").in(10, 1e6);
    o.real("h2_tolerance", &Parameters::h2_tolerance, "", "relative error target of the H2 integral (4.59)")
        .above(0.0)
        .at_most(1e-2);
    o.check("w_max", [](const Parameters& p) { return p.w_max > p.w_min; }, "w_max must exceed w_min",
            "set w_max > w_min");
    return o;
}

using frequency_response::CMat;
using frequency_response::PlantResponse;
using frequency_response::Value;

namespace {

// The integrand vector f = [||T||_F^2, 2 Re tr(T* dT_1), ...] at w (`point` and `weight` are
// reused workspace).
void integrand(const PlantResponse& T, double w, bool gradient, PlantResponse::Point& point, CMat& weight, Vec& f) {
    T.evaluate(w, point);
    const CMat& t = point.T();
    f.resize(1 + (gradient ? T.design_size() : 0));
    f[0] = t.squaredNorm();
    if (gradient) {
        weight = 2.0 * t;
        T.contract(point, weight, f.tail(T.design_size()));
    }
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
std::vector<Segment> initial_panels(const PlantResponse& T) {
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

Value optimistic_h2sq(const PlantResponse& T, const Parameters& p, bool gradient) {
    using GK = boost::math::quadrature::gauss_kronrod<double, 31>;
    using G15 = boost::math::quadrature::gauss<double, 15>;
    const auto& x = GK::abscissa();
    const auto& wk = GK::weights();
    const auto& wg = G15::weights();
    Value out;
    PlantResponse::Point point;
    CMat weight;
    Vec f_plus, f_minus, fs;
    auto f = [&](const Panel& panel, double t, Vec& out_f) {  // the integrand at t times |dw/dt|
        ++out.evaluations;
        double jacobian = 1.0;
        const double w = panel.frequency(t, jacobian);
        integrand(T, w, gradient, point, weight, out_f);
        out_f *= jacobian;
    };
    auto rule = [&](Segment& s) {
        const double c = 0.5 * (s.a + s.b), h = 0.5 * (s.b - s.a);
        f(s.panel, c, fs);
        Vec K = wk[0] * fs, G = wg[0] * fs;
        for (size_t i = 1; i < x.size(); ++i) {
            f(s.panel, c + h * x[i], f_plus);
            f(s.panel, c - h * x[i], f_minus);
            fs = f_plus + f_minus;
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
    const PlantResponse T(plant, gradient);
    const bool want_h2 = p.objective == Objective::h2;
    Evaluation ev;
    // The objective's value (with its gradient) always; the other one only for a report (`flexloc
    // eval`, the final point of a run, Python's report=True): optimizers and sweeps never read it,
    // and it cost 35-37 % of an evaluation on the Sec. 6.1 beam (the peak search for objective h2,
    // the H2 integral for hinf).
    const auto hinf_value = [&] { return frequency_response::peak(T, {p.w_min, p.w_max, p.grid_points}, gradient && !want_h2); };
    const auto h2_value = [&] { return optimistic_h2sq(T, p, gradient && want_h2); };
    const Value J = want_h2 ? h2_value() : hinf_value();
    ev.J = J.value;
    if (request.gradient) ev.gradient = gradient ? J.gradient : Vec::Zero(plant.design_size());
    ev.closed_loop_stable = true;  // no controller is designed
    ev.stability_margin = 0.0;
    int evaluations = J.evaluations;
    auto record = [&](const Value& v, bool is_hinf) {
        if (is_hinf) {
            ev.scalars["mnrd_hinf"] = v.value;
            ev.scalars["mnrd_hinf_frequency"] = v.frequency;
        } else {
            ev.scalars["mnrd_h2sq"] = v.value;
        }
    };
    record(J, !want_h2);
    if (request.report) {
        const Value other = want_h2 ? hinf_value() : h2_value();
        record(other, want_h2);
        evaluations += other.evaluations;
    }
    ev.scalars["mnrd_evaluations"] = evaluations;
    return ev;
}

}  // namespace flexloc::mnrd
