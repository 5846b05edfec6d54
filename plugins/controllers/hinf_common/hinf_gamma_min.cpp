// hinf_common, gamma_min: the bisection on the conditions of Sec. 4.1.2 with the frequency-domain
// lower bounds of the AREs, and the refinement of the active condition with its derivative.
#include "hinf.hpp"
#include "hinf_internal.hpp"

#include "flexloc/errors.hpp"
#include "frequency_response.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace flexloc::hinf {

namespace response = frequency_response;
using detail::d_spectral_radius;
using detail::SpectralRadius;
using detail::spectral_radius;

namespace {

// gamma^2 at which 1 + 4 a (c - b / g^2) = 0, with its partials in (a, b, c).
struct Threshold {
    double g2 = 0.0, da = 0.0, db = 0.0, dc = 0.0;
};
Threshold diagonal_threshold(double a, double b, double c) {
    const double den = 1.0 + 4.0 * a * c;
    Threshold t;
    t.g2 = 4.0 * a * b / den;
    t.da = 4.0 * b / den - 16.0 * a * b * c / (den * den);
    t.db = 4.0 * a / den;
    t.dc = -16.0 * a * a * b / (den * den);
    return t;
}

// The X-ARE (Y-ARE) Hamiltonian has an eigenvalue jw exactly when gamma is a singular value of
// (I - P12 P12^+) P11 (jw) (of P11 (I - P21^+ P21) (jw)), see frequency_response::Part; any stabilizing
// controller has ||T_zw(jw)|| >= both at every w, so each peak is a lower bound on gamma_min.
// The peak is the grid + Brent search of frequency_response::peak, plus w = 0: that grid starts at 0.1 rad/s,
// and with rate sensors P21(0) = D21, so the full-control response has a narrow peak at w = 0
// (0.29 on the Sec. 6.1 beam at (0.327, 0.600), down to half of it at w ~ 1e-5 for noise 1e-5).
response::Part threshold_part(bool x_are) { return x_are ? response::Part::full_information : response::Part::full_control; }
response::Value are_threshold(const GeneralizedPlant& plant, bool x_are) {
    const response::PlantResponse T(plant, false, threshold_part(x_are));
    const response::Value peak = response::peak(T, {}, false);
    const response::Value dc = response::singular_value_at(T, 0.0, false);  // not finite for a pole at s = 0
    return std::isfinite(dc.value) && dc.value > peak.value ? dc : peak;
}
// d/dx of that threshold: Re(u* dT v) of the top singular value at the peak frequency found above
// (the frequency's own movement does not change a maximum to first order). The search samples
// the same values with or without derivatives, so this is what a search on the response with
// derivatives gives, for one evaluation of dT instead of a search.
Vec are_threshold_gradient(const GeneralizedPlant& plant, bool x_are, double frequency) {
    const response::PlantResponse T(plant, true, threshold_part(x_are));
    return response::singular_value_at(T, frequency, true).gradient;
}
// One bound; false for a plant with a pole in the closed right half-plane (the frequency
// responses, and the argument above with a stable Youla parameter, need a stable plant).
bool are_bound(const GeneralizedPlant& plant, bool x_are, response::Value& out) {
    try {
        out = are_threshold(plant, x_are);
    } catch (const NumericalError& e) {
        if (e.condition() != "mnrd_unstable_plant") throw;
        return false;
    }
    return std::isfinite(out.value);
}

// Where a bound L is confirmed as gamma_min: the verdict at L (1 + bound_slack) holds. The same
// expression everywhere, so that a verdict asked there is found again (gamma_min remembers them).
constexpr double bound_slack = 1e-6;
double just_above(double L, const Parameters& p) { return std::min(L * (1.0 + bound_slack), p.gamma_max); }

// The verdict at gamma below an ARE's computed bound, without a Riccati solve. The bound is
// sigma_max of the part at a real frequency w_b, so at w_b the Popov function of the X-ARE,
// [P12*P12, P12*P11; P11*P12, P11*P11 - gamma^2 I], has >= nu + 1 positive eigenvalues for every
// gamma < bound (Schur complement on P12*P12 >= D12'D12 > 0, by D12'C1 = 0 and full column rank
// of D12, both checked by `scale`), and nu at w = infinity (P11(inf) = D11 = 0, checked by
// `scale`). It is continuous in w (the plant is stable, or there is no bound), so it is singular
// at some w in between: the Hamiltonian has the eigenvalue jw and the X-ARE (4.23) has no
// stabilizing solution. The Y-ARE (4.24) likewise (the dual Popov function, P21 P21* >= D21 D21').
// This is the verdict the Riccati solver gives there when it resolves the plant; the margin
// bound_slack keeps the bound's own rounding (a singular value at one frequency) out of it.
bool below_bound(bool have, const response::Value& bound, double g, bool x_are, Check& c) {
    if (!have || !(g < bound.value * (1.0 - bound_slack))) return false;
    c.kind = x_are ? "x_are" : "y_are";
    c.message = fmt::format("{} at gamma = {:.8g}: below its frequency-domain bound {:.10g} (w = {:.6g} rad/s) the "
                            "Hamiltonian has an imaginary-axis eigenvalue (no Riccati solve needed)",
                            x_are ? "X-ARE (4.23)" : "Y-ARE (4.24)", g, bound.value, bound.frequency);
    return true;
}

NumericalError work_limit(const char* where, int verdicts, double lo, double hi, const Check& fail) {
    return NumericalError("gamma_min_work_limit",
                          fmt::format("gamma_min: {} after {} Riccati solves (controller.gamma_verdicts), bracket "
                                      "[{:.10g}, {:.10g}]; the condition failing at the low end: {}",
                                      where, verdicts, lo, hi, fail.message.empty() ? std::string("none") : fail.message));
}

}  // namespace

Bracket bracket_gamma_min(const Verdict& verdict, const LowerBounds& bounds, const Parameters& p) {
    Bracket b;
    const double L = bounds.available ? std::max(bounds.x_are, bounds.y_are) : 0.0;
    Check bound;  // the verdict the bound L stands for
    // Bracket [lo, hi]: lo infeasible (or the bound L), hi feasible.
    double lo = L, hi = 0.0;
    Check fail;
    auto ask = [&](double g) {
        if (b.steps >= p.max_verdicts) throw work_limit("no bracket of the relative width gamma_tolerance", b.steps, lo, hi, fail);
        ++b.steps;
        return verdict(g);
    };
    auto infeasible = [&](const Check& f) {
        return NumericalError("gamma_infeasible",
                              fmt::format("no gamma <= gamma_max = {:.6g} satisfies the conditions of Sec. 4.1.2; "
                                          "at the largest gamma tried: {}", p.gamma_max, f.message));
    };
    if (L > 0.0) {
        const bool x = bounds.x_are >= bounds.y_are;
        bound.kind = x ? "x_are" : "y_are";
        bound.message = fmt::format("gamma = {:.10g} is the {} bound sup_w sigma_max({}) (at w = {:.6g} rad/s): the {} "
                                   "Hamiltonian has an imaginary-axis eigenvalue there",
                                   L, x ? "full-information" : "full-control", x ? "(I - P12 P12^+) P11" : "P11 (I - P21^+ P21)",
                                   x ? bounds.frequency_x : bounds.frequency_y, x ? "X-ARE (4.23)" : "Y-ARE (4.24)");
        if (L >= p.gamma_max) throw infeasible(bound);
    }
    fail = bound;
    // An ARE verdict above that ARE's own frequency-domain bound is not explained by an
    // imaginary-axis eigenvalue (a missing bound, y_are = 0, explains nothing).
    auto suspect = [&](const Check& f, double g) {
        return L > 0.0 && ((f.kind == "x_are" && g > bounds.x_are * (1.0 + 1e-6)) ||
                           (f.kind == "y_are" && g > bounds.y_are * (1.0 + 1e-6)));
    };
    // The upward search ends after max_unexplained_failures successive unexplained failures: the
    // Riccati solver cannot resolve the plant there (the Sec. 6.1 beam with 90 modes at sensor
    // noise 1e-5: the Y-ARE fails at every gamma from the bound to ~1e4, each verdict seconds).
    int unexplained = 0;
    double first_unexplained = 0.0;
    auto count_failure = [&](const Check& f, double g) {
        if (!suspect(f, g)) {
            unexplained = 0;
            return;
        }
        if (unexplained++ == 0) first_unexplained = g;
        if (unexplained == max_unexplained_failures) {
            const bool x = f.kind == "x_are";
            throw NumericalError("gamma_min_unresolved",
                                 fmt::format("gamma_min: the {} failed at {} successive gammas from {:.10g} to {:.10g}, "
                                             "all above its frequency-domain bound {:.10g}, where an imaginary-axis "
                                             "eigenvalue does not explain it: the Riccati solver cannot resolve this plant "
                                             "(a larger sensor-noise or control weight, or fewer modes, condition it "
                                             "better); at gamma = {:.10g}: {}",
                                             x ? "X-ARE (4.23)" : "Y-ARE (4.24)", unexplained, first_unexplained, g,
                                             x ? bounds.x_are : bounds.y_are, g, f.message));
        }
    };
    Check c;
    if (L > 0.0) {
        // Where a Riccati existence condition sets gamma_min it is L itself: one verdict just
        // above it, and the check below it, give the bracket.
        const double tight = just_above(L, p);
        c = ask(tight);
        if (c.ok()) {
            hi = tight;
        } else {
            lo = tight;
            fail = c;
            count_failure(c, tight);
        }
    }
    if (hi == 0.0) {
        hi = L > 0.0 ? std::min(L * (1.0 + 10.0 * p.gamma_tolerance), p.gamma_max) : std::min(1.0, p.gamma_max);
        c = ask(hi);
    }
    if (!c.ok()) {
        lo = hi;
        fail = c;
        count_failure(c, hi);
        for (;;) {
            if (hi >= p.gamma_max) throw infeasible(fail);
            hi = std::min(4.0 * hi, p.gamma_max);
            c = ask(hi);
            if (c.ok()) break;
            lo = hi;
            fail = c;
            count_failure(c, hi);
        }
    } else if (L == 0.0) {
        for (;;) {
            lo = hi / 4.0;
            c = ask(lo);
            if (!c.ok()) {
                fail = c;
                break;
            }
            hi = lo;
            if (hi < 1e-12) {
                b.lo = 0.0;
                b.hi = hi;
                b.fail.kind = "none";
                return b;
            }
        }
    } else if (lo == L) {
        // The bound is the infeasible end: a feasible verdict just below it contradicts it.
        const double below = L * (1.0 - 10.0 * p.gamma_tolerance);
        if (ask(below).ok()) {
            LowerBounds none;
            Parameters rest = p;
            rest.max_verdicts = p.max_verdicts - b.steps;
            Bracket again = bracket_gamma_min(verdict, none, rest);
            again.steps += b.steps;
            again.warnings.insert(again.warnings.begin(),
                                  fmt::format("every condition of Sec. 4.1.2 holds at gamma = {:.10g}, below the frequency-domain "
                                              "lower bound: {}; the bound is not used", below, bound.message));
            return again;
        }
    }
    auto bisect = [&] {
        while (hi / lo - 1.0 > p.gamma_tolerance) {
            const double mid = std::sqrt(lo * hi);
            if (!(mid > lo && mid < hi)) break;  // the tolerance is below the spacing of doubles
            c = ask(mid);
            if (c.ok()) hi = mid;
            else { lo = mid; fail = c; }
        }
    };
    bisect();
    // An unexplained verdict at lo: try points between L and lo. On the Sec. 6.1 beam at sensor
    // noise 1e-5 the filter ARE failed (SB02OD INFO = 5) at gamma = 4, 16, 64, 256 and passed at
    // 1024, and gamma_min came out 267 where 2.67 is attainable.
    const int probes = 6, rounds = 8;
    for (int round = 0; suspect(fail, lo); ++round) {
        if (round == rounds) {
            b.warnings.push_back(fmt::format("feasibility in gamma still non-monotone after {} rounds of checks: gamma_min = "
                                             "{:.10g} may be too large ({})", rounds, hi, fail.message));
            break;
        }
        // Log-spaced points from lo down to L: the lowest feasible one, and the highest
        // infeasible one below it (else L).
        double feasible = 0.0, below = L;
        Check below_fail = bound;
        for (int j = 1; j <= probes; ++j) {
            const double g = lo * std::pow(L / lo, j / (probes + 1.0));
            const Check cj = ask(g);
            if (cj.ok()) {
                feasible = g;
                below = L;
                below_fail = bound;
            } else if (feasible > 0.0 && below == L) {
                below = g;
                below_fail = cj;
            }
        }
        if (feasible == 0.0) break;  // consistent: the verdict at lo stands
        b.warnings.push_back(fmt::format("non-monotone feasibility in gamma: {} (at gamma = {:.10g}), but every condition of "
                                         "Sec. 4.1.2 holds at gamma = {:.10g} below it; gamma_min is searched below {:.10g}",
                                         fail.message, lo, feasible, feasible));
        hi = feasible;
        lo = below;
        fail = below_fail;
        bisect();
    }
    b.lo = lo;
    b.hi = hi;
    b.fail = fail;
    return b;
}

GammaMin gamma_min(const GeneralizedPlant& plant, const ScaledPlant& s, Method method, const Parameters& p,
                   bool derivatives) {
    GammaMin out;
    const int nd = plant.design_size();
    Riccati r;
    double lo = 0.0, hi = 0.0;
    Check fail;
    // Every Riccati solve of this gamma_min counts against p.max_verdicts.
    auto count = [&](const char* where) {
        if (out.bisection_steps >= p.max_verdicts) throw work_limit(where, out.bisection_steps, lo, hi, fail);
        ++out.bisection_steps;
    };
    // Pass/fail verdicts of the bracket need no refined X, Y (and are remembered: the bound's
    // confirmation asks the bracket's first gamma again); the Illinois iteration on
    // rho(X Y) / g^2 - 1 needs them (it must be smooth in g and x).
    // Below a computed frequency-domain bound the verdict needs no Riccati solve (the bracket's
    // check below the bound was a failing X-ARE solve with all of care's retries): see
    // below_bound. Counted like a solve, it is one of the bracket's verdicts.
    std::vector<std::pair<double, Check>> asked;
    response::Value x_bound, y_bound;
    bool have_x = false, have_y = false;  // computed (a bound may be 0: no disturbance reaches z that way)
    auto verdict = [&](double g) {
        for (const auto& [h, c] : asked)
            if (h == g) return c;
        count("bracketing gamma_min");
        Check c;
        if (!below_bound(have_x, x_bound, g, true, c) && !below_bound(have_y, y_bound, g, false, c))
            c = solve(plant, s, method, g, r, Accuracy::verdict);
        asked.emplace_back(g, c);
        return c;
    };
    auto check_refined = [&](double g) {
        count("refining the coupling condition");
        return solve(plant, s, method, g, r, Accuracy::refined);
    };
    // The frequency-domain bounds (exact method). The Y-ARE's is needed only when the verdict
    // just above the X-ARE's fails (on the thesis' beams and plates the X-ARE's is gamma_min).
    LowerBounds bounds;
    if (method == Method::exact && are_bound(plant, true, x_bound)) {
        have_x = true;
        bounds.x_are = x_bound.value;
        bounds.frequency_x = x_bound.frequency;
        bounds.available = true;
        if (!(x_bound.value > 0.0) || x_bound.value >= p.gamma_max || !verdict(just_above(x_bound.value, p)).ok()) {
            if (are_bound(plant, false, y_bound)) {
                have_y = true;
                bounds.y_are = y_bound.value;
                bounds.frequency_y = y_bound.frequency;
            } else {
                bounds = LowerBounds{};
            }
        }
    }
    const Bracket bracket = bracket_gamma_min(verdict, bounds, p);
    out.warnings = bracket.warnings;
    if (bracket.fail.kind == "none") {
        out.value = bracket.hi;
        out.d = Vec::Zero(nd);
        out.active = "none";
        out.warnings.push_back("gamma_min below 1e-12: every condition holds down to there");
        return out;
    }
    lo = bracket.lo;
    hi = bracket.hi;
    fail = bracket.fail;
    out.active = fail.kind;
    out.d = Vec::Zero(nd);
    // Refinement: gamma_min is the root of the active condition. Solving it to ~1e-13 makes
    // gamma = gamma_factor gamma_min (and so J) a smooth function of x, as the gradient assumes.
    if (method == Method::diagonal && (fail.kind == "x_are" || fail.kind == "y_are")) {
        const int i = fail.state;
        const bool x = fail.kind == "x_are";
        const double a = x ? s.lo1.value[i] : s.lc1.value[i], b = x ? s.lc1.value[i] : s.lo1.value[i],
                     c = x ? s.lc2.value[i] : s.lo2.value[i];
        const Threshold t = diagonal_threshold(a, b, c);
        out.value = std::sqrt(t.g2);
        if (derivatives)
            for (int k = 0; k < nd; ++k) {
                const double da = x ? s.lo1.d[k][i] : s.lc1.d[k][i], db = x ? s.lc1.d[k][i] : s.lo1.d[k][i],
                             dc = x ? s.lc2.d[k][i] : s.lo2.d[k][i];
                out.d[k] = (t.da * da + t.db * db + t.dc * dc) / (2.0 * out.value);
            }
        return out;
    }
    if (fail.kind == "coupling") {
        // phi(g) = rho(X Y) / g^2 - 1 changes sign in [lo, hi]; Illinois regula falsi keeps the
        // bracket. An iterate where X or Y fails counts as phi > 0 (infeasible side).
        auto phi = [&](double g, bool& valid) {
            const Check c = check_refined(g);
            valid = c.ok() || c.kind == "coupling";
            return valid ? r.rho / (g * g) - 1.0 : 1.0;
        };
        bool valid = true;
        double flo = phi(lo, valid), fhi = phi(hi, valid);
        int side = 0;
        for (int it = 0; it < 100 && hi / lo - 1.0 > 1e-14; ++it) {
            double g = (flo > 0 && fhi < 0 && valid) ? (lo * fhi - hi * flo) / (fhi - flo) : std::sqrt(lo * hi);
            if (!(g > lo && g < hi)) g = std::sqrt(lo * hi);
            if (!(g > lo && g < hi)) break;  // lo and hi adjacent doubles
            const double f = phi(g, valid);
            if (f == 0.0) { lo = hi = g; break; }
            if (f > 0) {
                lo = g; flo = f;
                if (side == -1) fhi *= 0.5;
                side = -1;
            } else {
                hi = g; fhi = f;
                if (side == 1) flo *= 0.5;
                side = 1;
            }
        }
        out.value = hi;
        if (derivatives) {
            const Check c = solve(plant, s, method, out.value, r);
            if (!c.ok() && c.kind != "coupling")
                throw NumericalError("gamma_min_refinement", "gamma_min refinement lost the Riccati solutions: " + c.message);
            differentiate(plant, s, method, r);
            const SpectralRadius sr = spectral_radius(r.X, r.Y);
            const double dphi_dg = d_spectral_radius(sr, r.X, r.Y, r.dX_dgamma, r.dY_dgamma) - 2.0 * out.value;
            for (int k = 0; k < nd; ++k) out.d[k] = -d_spectral_radius(sr, r.X, r.Y, r.dX[k], r.dY[k]) / dphi_dg;
        }
        return out;
    }
    // A Riccati existence condition is active. With an X-ARE (Y-ARE) whose Hamiltonian reaches
    // the imaginary axis, the threshold is the peak over w of sigma_max((I - P12 P12^+) P11)
    // (of P11 (I - P21^+ P21)), see frequency_response::Part: a smooth function of x (away from a peak switch)
    // with gradient Re(u* dT v) at the peak, far better resolved than a Riccati solver's
    // pass/fail near coalescing imaginary-axis eigenvalues. Used when the bisection bracket
    // confirms it and the AREs hold just above it (the bracket's first verdict, when it held).
    if (method == Method::exact && (fail.kind == "x_are" || fail.kind == "y_are")) {
        const bool x = fail.kind == "x_are";
        const response::Value peak = x && have_x ? x_bound : !x && have_y ? y_bound : are_threshold(plant, x);
        if (peak.value > lo * (1.0 - bound_slack) && peak.value <= hi * (1.0 + bound_slack) &&
            just_above(peak.value, p) > peak.value && verdict(just_above(peak.value, p)).ok()) {
            out.value = peak.value;
            out.frequency = peak.frequency;
            if (derivatives) out.d = are_threshold_gradient(plant, x, peak.frequency);
            return out;
        }
        out.warnings.push_back(fmt::format("the {} threshold {:.10g} (peak at w = {:.6g}) disagrees with the bisection "
                                           "bracket [{:.10g}, {:.10g}]: gamma_min refined by bisection",
                                           fail.kind, peak.value, peak.frequency, lo, hi));
    }
    // Otherwise (X or Y not >= 0, or no frequency-domain confirmation): keep bisecting to full
    // accuracy. Each loop is capped, and `solves` (this call's Riccati solves) at `cap`.
    auto refine = [&](const GeneralizedPlant& q, const ScaledPlant& sq, double a, double b, int& solves, int cap) {
        Riccati rq;
        auto feasible = [&](double g) {
            if (solves >= cap) throw work_limit("refining gamma_min by bisection", out.bisection_steps + solves, a, b, fail);
            ++solves;
            return solve(q, sq, method, g, rq, Accuracy::verdict).ok();
        };
        // Widen [a, b] until a is infeasible and b feasible (at most 10 steps of 1 % each: the
        // bracket's ends were verdicts already, a shifted plant moves gamma_min by ~1e-4), then
        // bisect to ~1e-13 (about 30 steps from the bracket's 1e-4; at most 64).
        constexpr int widen_steps = 10, bisection_cap = 64;
        int i = 0;
        for (; i < widen_steps && !feasible(b); ++i) b *= 1.01;
        int j = 0;
        for (; j < widen_steps && feasible(a); ++j) a /= 1.01;
        if (i == widen_steps || j == widen_steps)
            throw NumericalError("gamma_min_refinement",
                                 fmt::format("gamma_min refinement of the {} condition: no {} gamma within 1.01^{} of "
                                             "{:.10g}", fail.kind, i == widen_steps ? "feasible" : "infeasible",
                                             widen_steps, i == widen_steps ? b : a));
        for (int step = 0; step < bisection_cap && b / a - 1.0 > 1e-13; ++step) {
            const double mid = std::sqrt(a * b);
            if (!(mid > a && mid < b)) break;
            if (feasible(mid)) b = mid; else a = mid;
        }
        return b;
    };
    int solves = 0;
    out.value = refine(plant, s, lo, hi, solves, p.max_verdicts - out.bisection_steps);
    out.bisection_steps += solves;
    if (derivatives) {
        // No analytic sensitivity of the Hamiltonian's imaginary-axis eigenvalue pair is
        // implemented: d gamma_min / dx_k is the central difference of gamma_min along the plant's
        // own derivative direction, P +- h dP/dx_k, h = 1e-4. The threshold itself is only
        // reproducible to ~1e-8 relative (SB02OD near a coalescing imaginary eigenvalue pair of the
        // Hamiltonian), so this derivative is good to ~1e-3 and J's gradient to ~1-2 % (open issue).
        const double h = 1e-4;
        constexpr int widen_cap_and_bisection = 2 * 10 + 64;  // the loops of `refine`, per shifted plant
        auto shifted = [&](int k, double t) {
            GeneralizedPlant q = plant;
            for (DMat* m : {&q.A, &q.B1, &q.B2, &q.C1, &q.C2, &q.D11, &q.D12, &q.D21, &q.D22}) {
                if (static_cast<int>(m->d.size()) > k && m->d[k].size() == m->value.size()) m->value += t * m->d[k];
                m->d.clear();
            }
            const ScaledPlant sq = scale(q);
            int shifted_solves = 0;
            const double v = refine(q, sq, out.value * (1.0 - 1e-3), out.value * (1.0 + 1e-3), shifted_solves,
                                    widen_cap_and_bisection);
            out.bisection_steps += shifted_solves;
            return v;
        };
        for (int k = 0; k < nd; ++k) out.d[k] = (shifted(k, h) - shifted(k, -h)) / (2.0 * h);
        out.warnings.push_back(fmt::format("gamma_min = {:.8g} is set by {} (not the coupling condition): "
                                           "d gamma_min / dx by central differences along dP/dx",
                                           out.value, fail.kind));
    }
    return out;
}

}  // namespace flexloc::hinf
