#include "hinf.hpp"

#include "flexloc/control.hpp"
#include "flexloc/errors.hpp"
#include "flexloc/modal.hpp"
#include "mnrd.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <fmt/format.h>

#include <cmath>
#include <limits>

namespace flexloc::hinf {

std::vector<ParameterSpec> parameter_specs(double default_factor) {
    ParameterSpec factor{"gamma_factor", ParamType::real, default_factor, "",
                         "suboptimality: the controller is designed at gamma = gamma_factor * gamma_min", 1.0, {}, true};
    ParameterSpec tol{"gamma_tolerance", ParamType::real, 1e-4, "",
                      "relative width of the gamma bisection bracket before the active condition is refined", 0.0, 0.1, true};
    ParameterSpec gmax{"gamma_max", ParamType::real, 1e8, "",
                       "largest gamma tried; no feasible gamma below it is NumericalError(gamma_infeasible)", 0.0, {}, true};
    ParameterSpec verdicts{"gamma_verdicts", ParamType::integer, 200LL, "",
                           "most Riccati solves gamma_min may spend (bracket, bisection and root-finder together) before "
                           "NumericalError(gamma_min_work_limit)", 1.0, 10000.0};
    return {factor, tol, gmax, verdicts};
}

Parameters read_parameters(const ParameterSet& set) {
    return {set.real("gamma_factor"), set.real("gamma_tolerance"), set.real("gamma_max"),
            set.integer_as_int("gamma_verdicts")};
}

namespace {

Mat block_diag(const Mat& a, const Mat& b) {
    Mat m = Mat::Zero(a.rows() + b.rows(), a.cols() + b.cols());
    m.topLeftCorner(a.rows(), a.cols()) = a;
    m.bottomRightCorner(b.rows(), b.cols()) = b;
    return m;
}

// Sec. 4.1.2 assumption 2: full column rank of D12 (every control input is penalized) and full
// row rank of D21 (every sensor is noisy); otherwise the AREs have R singular.
void check_rank(const Mat& D, bool columns, const char* condition, const std::string& fix) {
    const Eigen::JacobiSVD<Mat> svd(D);
    const Vec sv = svd.singularValues();
    const int needed = static_cast<int>(columns ? D.cols() : D.rows());
    const double smax = sv.size() ? sv[0] : 0.0;
    const double smin = sv.size() == needed ? sv[needed - 1] : 0.0;
    if (sv.size() < needed || !(smin > 1e-12 * std::max(1.0, smax)))
        throw NumericalError(condition, fmt::format("{}: {} x {} matrix has smallest singular value {:.3g} (largest {:.3g}), "
                                                    "it must have full {} rank for the H-infinity AREs; {}",
                                                    condition, D.rows(), D.cols(), smin, smax, columns ? "column" : "row", fix));
}

DMat scaled(const DMat& m, const Mat* left, const Mat* right) {
    DMat r;
    auto apply = [&](const Mat& x) { Mat y = x; if (left) y = *left * y; if (right) y = y * *right; return y; };
    r.value = apply(m.value);
    for (const Mat& d : m.d) r.d.push_back(apply(d));
    return r;
}

// rho(X Y) with its right eigenvector v and left eigenvector u = Y v (X, Y symmetric >= 0 make
// the eigenvalues of X Y real and non-negative, and Y X (Y v) = lambda Y v).
struct SpectralRadius {
    double value = 0.0;
    Vec v, u;
};
SpectralRadius spectral_radius(const Mat& X, const Mat& Y) {
    SpectralRadius r;
    const int n = static_cast<int>(X.rows());
    if (X.isDiagonal(0.0) && Y.isDiagonal(0.0)) {
        Eigen::Index k = 0;
        r.value = X.diagonal().cwiseProduct(Y.diagonal()).maxCoeff(&k);
        r.v = Vec::Unit(n, k);
    } else {
        const Eigen::EigenSolver<Mat> es(X * Y);
        Eigen::Index k = 0;
        r.value = es.eigenvalues().real().maxCoeff(&k);
        r.v = es.eigenvectors().col(k).real();
    }
    r.u = Y * r.v;
    return r;
}
double d_spectral_radius(const SpectralRadius& r, const Mat& X, const Mat& Y, const Mat& dX, const Mat& dY) {
    const double uv = r.u.dot(r.v);
    return uv != 0.0 ? r.u.dot((dX * Y + X * dY) * r.v) / uv : 0.0;
}

// Stabilizing root of kappa v^2 + v - a = 0, kappa = c - b / g^2 ((4.40)-(4.43)), written as
// v = 2a / (1 + q), q = sqrt(1 + 4 a kappa) ((4.83)-(4.84) without the cancellation at small
// kappa). The closed-loop mode of the diagonal ARE has real part -zeta w q (or a q for a real
// pole), so the root is stabilizing exactly when q > 0. For X: (a, b, c) = (l_o1, l_c1, l_c2);
// for Y: (l_c1, l_o1, l_o2).
struct Root {
    bool ok = false;
    double disc = 0.0, v = 0.0, da = 0.0, db = 0.0, dc = 0.0, dg = 0.0;
};
Root diagonal_root(double a, double b, double c, double g) {
    Root r;
    const double kappa = c - b / (g * g);
    r.disc = 1.0 + 4.0 * a * kappa;
    if (!(r.disc > 0.0)) return r;
    r.ok = true;
    const double q = std::sqrt(r.disc);
    r.v = 2.0 * a / (1.0 + q);
    const double w = -2.0 * a / ((1.0 + q) * (1.0 + q));  // dv/dq
    r.da = 2.0 / (1.0 + q) + w * 2.0 * kappa / q;
    r.db = w * (-2.0 * a / (g * g * q));
    r.dc = w * 2.0 * a / q;
    r.dg = w * 4.0 * a * b / (g * g * g * q);
    return r;
}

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

}  // namespace

ScaledPlant scale(const GeneralizedPlant& g) {
    auto nonzero = [](const Mat& m) { return m.size() > 0 && m.cwiseAbs().maxCoeff() > 0.0; };
    if (nonzero(g.D11.value) || nonzero(g.D22.value))
        throw NumericalError("hinf_feedthrough", "H-infinity design (Sec. 4.1.2, assumption 5) needs D11 = 0 and D22 = 0");
    check_rank(g.D12.value, true, "D12_rank_deficient",
               "every control input needs a nonzero control weight W_in ([weights] control)");
    check_rank(g.D21.value, false, "D21_rank_deficient",
               "every sensor needs a nonzero sensor-noise weight W_sn ([weights] sensor_noise)");
    const Mat& D12 = g.D12.value;
    const Mat& D21 = g.D21.value;
    // Assumption 3' (D12'C1 = 0, B1 D21' = 0) holds for static control and noise weights; the
    // central controller (4.25) is the one for that case.
    const double cross12 = (D12.transpose() * g.C1.value).norm(), cross21 = (g.B1.value * D21.transpose()).norm();
    if (cross12 > 1e-12 * D12.norm() * std::max(1.0, g.C1.value.norm()) ||
        cross21 > 1e-12 * D21.norm() * std::max(1.0, g.B1.value.norm()))
        throw NumericalError("hinf_cross_terms",
                             fmt::format("the central controller (4.25) needs D12'C1 = 0 and B1 D21' = 0 (|D12'C1| = {:.3g}, "
                                         "|B1 D21'| = {:.3g}): use static control and sensor-noise weights",
                                         cross12, cross21));
    ScaledPlant s;
    s.R1 = D12.transpose() * D12;
    s.R2 = D21 * D21.transpose();
    // (4.78)-(4.79): S_u = R1^(1/2), S_y = R2^(-1/2) (symmetric square roots).
    s.Su_inv = Eigen::SelfAdjointEigenSolver<Mat>(s.R1).operatorInverseSqrt();
    s.Sy = Eigen::SelfAdjointEigenSolver<Mat>(s.R2).operatorInverseSqrt();
    s.A = g.A;
    s.B1 = g.B1;
    s.C1 = g.C1;
    s.B2 = scaled(g.B2, nullptr, &s.Su_inv);  // (4.82), derivatives (5.36)
    s.C2 = scaled(g.C2, &s.Sy, nullptr);
    s.B2_unscaled = g.B2.value;
    s.C2_unscaled = g.C2.value;
    if (g.block_diagonal) {
        s.lc1 = diagonal_gramian(g, s.B1, true);
        s.lc2 = diagonal_gramian(g, s.B2, true);
        s.lo1 = diagonal_gramian(g, s.C1, false);
        s.lo2 = diagonal_gramian(g, s.C2, false);
    }
    return s;
}

Check solve(const GeneralizedPlant& plant, const ScaledPlant& s, Method method, double gamma, Riccati& out,
            Accuracy accuracy) {
    out = Riccati{};
    out.gamma = gamma;
    const int n = plant.states();
    const double g2 = gamma * gamma;
    Check c;
    if (method == Method::diagonal) {
        Vec x(n), y(n);
        for (int i = 0; i < n; ++i) {
            const Root rx = diagonal_root(s.lo1.value[i], s.lc1.value[i], s.lc2.value[i], gamma);
            if (!rx.ok) {
                c.kind = "x_are";
                c.state = i;
                c.message = fmt::format("diagonal X-ARE (4.40) has no stabilizing root for state {} at gamma = {:.8g} "
                                        "(1 + 4 l_o1 kappa_c = {:.3g} <= 0)", i, gamma, rx.disc);
                return c;
            }
            const Root ry = diagonal_root(s.lc1.value[i], s.lo1.value[i], s.lo2.value[i], gamma);
            if (!ry.ok) {
                c.kind = "y_are";
                c.state = i;
                c.message = fmt::format("diagonal Y-ARE (4.41) has no stabilizing root for state {} at gamma = {:.8g} "
                                        "(1 + 4 l_c1 kappa_e = {:.3g} <= 0)", i, gamma, ry.disc);
                return c;
            }
            x[i] = rx.v;
            y[i] = ry.v;
        }
        // x_i, y_i >= 0 holds by construction (2a / (1 + q) with a >= 0).
        out.X = x.asDiagonal();
        out.Y = y.asDiagonal();
    } else {
        const int nw = static_cast<int>(s.B1.value.cols()), nz = static_cast<int>(s.C1.value.rows());
        const Mat& A = s.A.value;
        // (4.23) as A'X + XA - X B R^-1 B' X + C1'C1 = 0 with B = [B2 B1], R = diag(D12'D12, -g^2 I);
        // (4.24) likewise on (A', [C2' C1'], B1 B1', diag(D21 D21', -g^2 I)). SB02OD never forms
        // R^-1, so a sensor-noise weight of 1e-5 (R2 = 1e-10) costs no accuracy.
        Mat Bx(n, s.B2_unscaled.cols() + nw);
        Bx << s.B2_unscaled, s.B1.value;
        const Mat Rx = block_diag(s.R1, -g2 * Mat::Identity(nw, nw));
        try {
            out.X = control::care(A, Bx, s.C1.value.transpose() * s.C1.value, Rx, Mat());
        } catch (const NumericalError& e) {
            c.kind = "x_are";
            c.message = fmt::format("X-ARE (4.23) at gamma = {:.8g}: {} [{}]", gamma, e.what(), e.condition());
            return c;
        }
        Mat By(n, s.C2_unscaled.rows() + nz);
        By << s.C2_unscaled.transpose(), s.C1.value.transpose();
        const Mat Ry = block_diag(s.R2, -g2 * Mat::Identity(nz, nz));
        try {
            // margin_factor 1: with tiny sensor noise the filter has huge low-rank gains and a true
            // pole near the rate sensors' zero at s = 0 (about -5e-6 on the Sec. 6.1 beam); care
            // judges it on SB02OD's pencil spectrum, at eps times the pencil's size.
            out.Y = control::care(A.transpose(), By, s.B1.value * s.B1.value.transpose(), Ry, Mat(), 1.0);
        } catch (const NumericalError& e) {
            c.kind = "y_are";
            c.message = fmt::format("Y-ARE (4.24) at gamma = {:.8g}: {} [{}]", gamma, e.what(), e.condition());
            return c;
        }
        // X, Y >= 0 is judged on SB02OD's solutions (U2 U1^-1 of the stable deflating subspace),
        // like every verdict of the gamma bisection. The refined solutions below are the same
        // matrices to their conditioning, but Y's near-null direction (smallest eigenvalue ~1e-14
        // of the largest on the Sec. 6.1 beam) can come out at -7e-6 relative after refinement
        // at sensor noise 1e-5, which would contradict the bisection's verdict at the same gamma.
        for (const auto& [M, name] : {std::pair<const Mat*, const char*>{&out.X, "x_psd"}, {&out.Y, "y_psd"}}) {
            const Vec ev = Eigen::SelfAdjointEigenSolver<Mat>(*M, Eigen::EigenvaluesOnly).eigenvalues();
            const double scale = std::max(ev.cwiseAbs().maxCoeff(), std::numeric_limits<double>::min());
            // Why 1e-6 relative: along gamma the stabilizing solution grows monotonically as gamma
            // falls (dX/dgamma <= 0, X >= X_H2 >= 0) until it blows up through a singular U1 and
            // comes back indefinite with a large negative eigenvalue; a genuine failure is never
            // a tiny one. Tiny negative eigenvalues are roundoff in a near-null direction: -1.7e-9
            // relative on the Sec. 6.1 beam at noise 1e-5 near (0.503, 0.498), which with the old
            // -1e-9 bound made Y >= 0 "active" at 2.71185 while a design reaches ||T_zw|| = 2.70925.
            if (ev[0] < -1e-6 * scale) {
                c.kind = name;
                c.message = fmt::format("{} >= 0 fails at gamma = {:.8g}: smallest eigenvalue {:.3g} (largest |lambda| {:.3g})",
                                        name[0] == 'x' ? "X_inf" : "Y_inf", gamma, ev[0], scale);
                return c;
            }
        }
        // SB02OD's filter solution at sensor noise 1e-5 has a residual of 1e-11..3e-6 relative to
        // the ARE's terms, varying from point to point; it moved the filter's slow pole (at
        // (0.15, 0.8): -6.6e-6 instead of -7.5e-5, J 4e-4 too high) and put ~1e-6 relative noise
        // into J (hinf_exact/README.md). Newton in extended precision removes it; X, Y feed J, the
        // gradient and the coupling root-finder from here.
        // Where SB02OD's solution is not stabilizing in extended precision (its slow pole on the
        // wrong side: +3e-6 at a point next to (0.15, 0.8) on the beam), the ARE is solved again
        // from the Hamiltonian in long double and refined from there.
        if (accuracy == Accuracy::refined) {
            auto refined = [&](const char* kind, const Mat& At, const Mat& P, const Mat& N, const Mat& M, const Mat& B,
                               const Mat& Q, const Mat& R, const Mat& start, Mat& result) {
                control::CareRefinement f = control::refine_care(At, P, N, M, start);
                if (!f.start_stabilizing) {
                    try {
                        f = control::refine_care(At, P, N, M, control::care_long_double(At, B, Q, R, Mat(), 1.0));
                    } catch (const NumericalError& e) {
                        c.kind = kind;
                        c.message = fmt::format("{} at gamma = {:.8g}: SB02OD's solution is not stabilizing in extended "
                                                "precision and the long-double Hamiltonian gives none: {}",
                                                kind[0] == 'x' ? "X-ARE (4.23)" : "Y-ARE (4.24)", gamma, e.what());
                        return false;
                    }
                    if (!f.start_stabilizing) {
                        c.kind = kind;
                        c.message = fmt::format("{} at gamma = {:.8g}: no solution that is stabilizing in extended precision "
                                                "(SB02OD's and the long-double Hamiltonian's)",
                                                kind[0] == 'x' ? "X-ARE (4.23)" : "Y-ARE (4.24)", gamma);
                        return false;
                    }
                }
                result = f.X;
                return true;
            };
            if (!refined("x_are", A, s.B2.value, s.B1.value / gamma, s.C1.value.transpose(), Bx,
                         s.C1.value.transpose() * s.C1.value, Rx, out.X, out.X))
                return c;
            if (!refined("y_are", A.transpose(), s.C2.value.transpose(), s.C1.value.transpose() / gamma, s.B1.value, By,
                         s.B1.value * s.B1.value.transpose(), Ry, out.Y, out.Y))
                return c;
        }
    }
    out.rho = spectral_radius(out.X, out.Y).value;
    if (!(out.rho < g2)) {
        c.kind = "coupling";
        c.message = fmt::format("coupling condition rho(X Y) < gamma^2 fails at gamma = {:.8g}: rho(X Y) = {:.8g}", gamma, out.rho);
        if (method == Method::diagonal) {
            Eigen::Index k = 0;
            out.X.diagonal().cwiseProduct(out.Y.diagonal()).maxCoeff(&k);
            c.state = static_cast<int>(k);
        }
    }
    return c;
}

void differentiate(const GeneralizedPlant& plant, const ScaledPlant& s, Method method, Riccati& r) {
    const int n = plant.states(), nd = plant.design_size();
    const double g = r.gamma;
    r.dX.assign(nd, Mat());
    r.dY.assign(nd, Mat());
    if (method == Method::diagonal) {
        // (5.30)-(5.31): per state, the differentiated quadratic (4.40)-(4.41)
        // (2 kappa x + 1) dx = d l_o1 - x^2 d kappa; the thesis prints the denominator with
        // +gamma^-2 l_c1 where kappa_c = l_c2 - gamma^-2 l_c1 gives a minus sign. Written here
        // through the closed-form root, which is the same derivative.
        Vec dxg(n), dyg(n);
        std::vector<Vec> dx(nd, Vec(n)), dy(nd, Vec(n));
        for (int i = 0; i < n; ++i) {
            const Root rx = diagonal_root(s.lo1.value[i], s.lc1.value[i], s.lc2.value[i], g);
            const Root ry = diagonal_root(s.lc1.value[i], s.lo1.value[i], s.lo2.value[i], g);
            dxg[i] = rx.dg;
            dyg[i] = ry.dg;
            for (int k = 0; k < nd; ++k) {
                dx[k][i] = rx.da * s.lo1.d[k][i] + rx.db * s.lc1.d[k][i] + rx.dc * s.lc2.d[k][i];
                dy[k][i] = ry.da * s.lc1.d[k][i] + ry.db * s.lo1.d[k][i] + ry.dc * s.lo2.d[k][i];
            }
        }
        r.dX_dgamma = dxg.asDiagonal();
        r.dY_dgamma = dyg.asDiagonal();
        for (int k = 0; k < nd; ++k) {
            r.dX[k] = dx[k].asDiagonal();
            r.dY[k] = dy[k].asDiagonal();
        }
        return;
    }
    // (5.32)-(5.33) for d/dx_k and d/dgamma in the factored form of control::care_derivatives:
    // X-ARE with P = B2~, N = B1 / g, M = C1'; Y-ARE on A' with P = C2~', N = C1' / g, M = B1.
    const double g2 = g * g;
    const Mat& A = s.A.value;
    const Mat &B1 = s.B1.value, &B2 = s.B2.value, &C1 = s.C1.value, &C2 = s.C2.value;
    std::vector<control::CareDirection> x_dirs, y_dirs;
    x_dirs.push_back({Mat(), Mat(), -B1 / g2, Mat()});
    y_dirs.push_back({Mat(), Mat(), -C1.transpose() / g2, Mat()});
    for (int k = 0; k < nd; ++k) {
        x_dirs.push_back({s.A.d[k], s.B2.d[k], s.B1.d[k] / g, s.C1.d[k].transpose()});
        y_dirs.push_back({s.A.d[k].transpose(), s.C2.d[k].transpose(), s.C1.d[k].transpose() / g, s.B1.d[k]});
    }
    std::vector<Mat> dX = control::care_derivatives(A, B2, B1 / g, C1.transpose(), r.X, x_dirs);
    std::vector<Mat> dY = control::care_derivatives(A.transpose(), C2.transpose(), C1.transpose() / g, B1, r.Y, y_dirs);
    r.dX_dgamma = dX[0];
    r.dY_dgamma = dY[0];
    for (int k = 0; k < nd; ++k) {
        r.dX[k] = dX[k + 1];
        r.dY[k] = dY[k + 1];
    }
}

namespace {

// The X-ARE (Y-ARE) Hamiltonian has an eigenvalue jw exactly when gamma is a singular value of
// (I - P12 P12^+) P11 (jw) (of P11 (I - P21^+ P21) (jw)), see mnrd::Part; any stabilizing
// controller has ||T_zw(jw)|| >= both at every w, so each peak is a lower bound on gamma_min.
// The peak is MNRD's grid + Brent search, plus w = 0: that grid starts at 0.1 rad/s,
// and with rate sensors P21(0) = D21, so the full-control response has a narrow peak at w = 0
// (0.29 on the Sec. 6.1 beam at (0.327, 0.600), down to half of it at w ~ 1e-5 for noise 1e-5).
mnrd::Part threshold_part(bool x_are) { return x_are ? mnrd::Part::full_information : mnrd::Part::full_control; }
mnrd::Value are_threshold(const GeneralizedPlant& plant, bool x_are) {
    const mnrd::OptimisticResponse T(plant, false, threshold_part(x_are));
    const mnrd::Value peak = mnrd::optimistic_hinf(T, mnrd::Parameters{}, false);
    const mnrd::Value dc = mnrd::singular_value_at(T, 0.0, false);  // not finite for a pole at s = 0
    return std::isfinite(dc.value) && dc.value > peak.value ? dc : peak;
}
// d/dx of that threshold: Re(u* dT v) of the top singular value at the peak frequency found above
// (the frequency's own movement does not change a maximum to first order). The search samples
// the same values with or without derivatives, so this is what a search on the response with
// derivatives gives, for one evaluation of dT instead of a search.
Vec are_threshold_gradient(const GeneralizedPlant& plant, bool x_are, double frequency) {
    const mnrd::OptimisticResponse T(plant, true, threshold_part(x_are));
    return mnrd::singular_value_at(T, frequency, true).gradient;
}
// One bound; false for a plant with a pole in the closed right half-plane (the frequency
// responses, and the argument above with a stable Youla parameter, need a stable plant).
bool are_bound(const GeneralizedPlant& plant, bool x_are, mnrd::Value& out) {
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
    std::vector<std::pair<double, Check>> asked;
    auto verdict = [&](double g) {
        for (const auto& [h, c] : asked)
            if (h == g) return c;
        count("bracketing gamma_min");
        const Check c = solve(plant, s, method, g, r, Accuracy::verdict);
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
    mnrd::Value x_bound, y_bound;
    bool have_x = false, have_y = false;  // computed (a bound may be 0: no disturbance reaches z that way)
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
    // (of P11 (I - P21^+ P21)), see mnrd::Part: a smooth function of x (away from a peak switch)
    // with gradient Re(u* dT v) at the peak, far better resolved than a Riccati solver's
    // pass/fail near coalescing imaginary-axis eigenvalues. Used when the bisection bracket
    // confirms it and the AREs hold just above it (the bracket's first verdict, when it held).
    if (method == Method::exact && (fail.kind == "x_are" || fail.kind == "y_are")) {
        const bool x = fail.kind == "x_are";
        const mnrd::Value peak = x && have_x ? x_bound : !x && have_y ? y_bound : are_threshold(plant, x);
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

DClosedLoop central_closed_loop(const GeneralizedPlant& plant, const ScaledPlant& s, double gamma, const Mat& X,
                                const Mat& Y, const std::vector<Mat>& dX, const std::vector<Mat>& dY, const Vec& dgamma) {
    const int n = static_cast<int>(X.rows());
    const double g2i = 1.0 / (gamma * gamma);
    const Mat& A = s.A.value;
    const Mat& B1 = s.B1.value;
    const Mat& B2 = s.B2.value;
    const Mat& C1 = s.C1.value;
    const Mat& C2 = s.C2.value;
    const Mat D12 = plant.D12.value * s.Su_inv;  // D12~ (4.82)
    const Mat D21 = s.Sy * plant.D21.value;      // D21~
    const Mat F = -B2.transpose() * X;           // (4.25)
    const Mat L = -Y * C2.transpose();
    const Mat Z = Eigen::PartialPivLU<Mat>(Mat::Identity(n, n) - g2i * Y * X).inverse();
    const Mat B1B1 = B1 * B1.transpose();
    // The blocks of A_e = [A + B2~F, -B2~F; -W, A + W + Z L C2~], W = g^-2 B1 B1'X, and
    // B_e = [B1; B1 + Z L D21~], C_e = [C1 + D12~F, -D12~F].
    auto assemble = [&](const Mat& BF, const Mat& W, const Mat& dA, const Mat& ZLC2, const Mat& dB1, const Mat& ZLD21,
                        const Mat& dC1, const Mat& DF, DMat& Ae, DMat& Be, DMat& Ce, bool value) {
        Mat a(2 * n, 2 * n), b(2 * n, B1.cols()), c(C1.rows(), 2 * n);
        a << dA + BF, -BF, -W, dA + W + ZLC2;
        b << dB1, dB1 + ZLD21;
        c << dC1 + DF, -DF;
        if (value) {
            Ae.value = a;
            Be.value = b;
            Ce.value = c;
        } else {
            Ae.d.push_back(a);
            Be.d.push_back(b);
            Ce.d.push_back(c);
        }
    };
    DClosedLoop loop;
    assemble(B2 * F, g2i * B1B1 * X, A, Z * L * C2, B1, Z * L * D21, C1, D12 * F, loop.A, loop.B, loop.C, true);
    for (size_t k = 0; k < dX.size(); ++k) {
        // (5.34)-(5.35) in these coordinates, plus the gamma terms (gamma follows gamma_min(x)).
        const double dg2i = -2.0 * g2i / gamma * dgamma[static_cast<Eigen::Index>(k)];
        const Mat dF = -s.B2.d[k].transpose() * X - B2.transpose() * dX[k];
        const Mat dL = -dY[k] * C2.transpose() - Y * s.C2.d[k].transpose();
        const Mat dZ = Z * (dg2i * Y * X + g2i * (dY[k] * X + Y * dX[k])) * Z;
        const Mat dB1B1 = s.B1.d[k] * B1.transpose() + B1 * s.B1.d[k].transpose();
        const Mat dZL = dZ * L + Z * dL;
        assemble(s.B2.d[k] * F + B2 * dF, dg2i * B1B1 * X + g2i * (dB1B1 * X + B1B1 * dX[k]), s.A.d[k],
                 dZL * C2 + Z * L * s.C2.d[k], s.B1.d[k], dZL * D21, s.C1.d[k], D12 * dF, loop.A, loop.B, loop.C, false);
    }
    loop.D.value = plant.D11.value;
    for (size_t k = 0; k < dX.size(); ++k) loop.D.d.push_back(Mat::Zero(plant.D11.value.rows(), plant.D11.value.cols()));
    // The central controller (4.25) in its own coordinates x_hat = x - e, mapped back by (4.85)
    // (y~ = S_y y, u = S_u^-1 u~): A_K = A + B2~F + W + Z L C2~, B_K = -Z L S_y, C_K = S_u^-1 F.
    loop.controller = StateSpace{A + B2 * F + g2i * B1B1 * X + Z * L * C2, -Z * L * s.Sy, s.Su_inv * F,
                                 Mat::Zero(s.Su_inv.rows(), s.Sy.cols())};
    return loop;
}

namespace {

void fill_tables(const GeneralizedPlant& plant, const ScaledPlant& s, const Riccati& r, Method method, Evaluation& ev) {
    // Table 6.5 style: the diagonal X, Y next to the exact ARE solutions at the same gamma.
    const std::string tag = method == Method::diagonal ? "diag" : "exact";
    ev.tables["xinf_" + tag] = r.X.diagonal();
    ev.tables["yinf_" + tag] = r.Y.diagonal();
    if (method == Method::diagonal) {
        Riccati exact;
        const Check c = solve(plant, s, Method::exact, r.gamma, exact);
        if (c.ok() || c.kind == "coupling") {
            ev.tables["xinf_exact"] = exact.X.diagonal();
            ev.tables["yinf_exact"] = exact.Y.diagonal();
            ev.scalars["rho_xy_exact"] = exact.rho;
        } else {
            ev.warnings.push_back("tables: the exact AREs have no admissible solution at the low-authority gamma: " + c.message);
        }
        ev.tables["lc1_diag"] = s.lc1.value;
        ev.tables["lc2_diag"] = s.lc2.value;
        ev.tables["lo1_diag"] = s.lo1.value;
        ev.tables["lo2_diag"] = s.lo2.value;
    }
}

}  // namespace

Evaluation evaluate(const GeneralizedPlant& plant, Method method, const Parameters& p, const EvaluationRequest& request) {
    if (method == Method::diagonal && !plant.block_diagonal)
        throw Error("low-authority H-infinity controller: the generalized plant must be block-diagonalized (Thm 2.6.1) first");
    const ScaledPlant s = scale(plant);
    const bool gradient = request.gradient && plant.design_size() > 0;
    const GammaMin gm = gamma_min(plant, s, method, p, gradient);
    const double gamma = p.gamma_factor * gm.value;
    Riccati r;
    const Check c = solve(plant, s, method, gamma, r);
    if (!c.ok())
        throw NumericalError("gamma_infeasible", fmt::format("gamma = {} * gamma_min = {:.8g} is not admissible: {}",
                                                             p.gamma_factor, gamma, c.message));
    std::vector<Mat> dX, dY;
    Vec dgamma;
    if (gradient) {
        differentiate(plant, s, method, r);
        dgamma = p.gamma_factor * gm.d;
        for (int k = 0; k < plant.design_size(); ++k) {
            dX.push_back(r.dX[k] + r.dX_dgamma * dgamma[k]);
            dY.push_back(r.dY[k] + r.dY_dgamma * dgamma[k]);
        }
    }
    Evaluation ev = evaluate_closed_loop(central_closed_loop(plant, s, gamma, r.X, r.Y, dX, dY, dgamma), request);
    ev.scalars["gamma_min"] = gm.value;
    ev.scalars["gamma"] = gamma;
    ev.scalars["rho_xy"] = r.rho;
    if (gm.frequency > 0.0) ev.scalars["gamma_min_frequency"] = gm.frequency;
    ev.scalars["gamma_min_riccati_solves"] = gm.bisection_steps;  // the work gamma_min took (issue 14 item 6)
    for (int k = 0; k < gm.d.size(); ++k) ev.scalars[fmt::format("d_gamma_min_dx{}", k + 1)] = gm.d[k];
    for (const std::string& w : gm.warnings) ev.warnings.push_back(w);
    if (ev.scalars.count("closed_loop_hinf") && !(ev.scalars.at("closed_loop_hinf") < gamma))
        ev.warnings.push_back(fmt::format("closed-loop H-infinity norm {:.8g} is not below gamma = {:.8g}{}",
                                          ev.scalars.at("closed_loop_hinf"), gamma,
                                          method == Method::diagonal ? " (the diagonal AREs are an approximation)" : ""));
    if (request.tables) fill_tables(plant, s, r, method, ev);
    return ev;
}

}  // namespace flexloc::hinf
