#include "mnrd.hpp"

#include "flexloc/errors.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <boost/math/quadrature/gauss.hpp>
#include <boost/math/quadrature/gauss_kronrod.hpp>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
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
    p.grid_points = static_cast<int>(set.integer("grid_points"));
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
    for (int k = 0; k < nd_; ++k) {
        dC1V_.push_back(complex_of(g.C1.d[k]) * V);
        dC2V_.push_back(complex_of(g.C2.d[k]) * V);
        E_.push_back(Vlu.solve(complex_of(g.A.d[k]) * V));
        dG1_.push_back(Vlu.solve(complex_of(g.B1.d[k])));
        dG2_.push_back(Vlu.solve(complex_of(g.B2.d[k])));
        dD11_.push_back(complex_of(g.D11.d[k]));
        dD12_.push_back(complex_of(g.D12.d[k]));
        dD21_.push_back(complex_of(g.D21.d[k]));
    }
}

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
            const CMat dDG1 = D.asDiagonal() * (E_[k] * DG1 + dG1_[k]);
            const CMat dP11 = dC1V_[k] * DG1 + C1V_ * dDG1 + dD11_[k];
            CMat dP11Pi21 = dP11;
            if (y_side) {
                const CMat dP21 = dC2V_[k] * DG1 + C2V_ * dDG1 + dD21_[k];
                dP11Pi21 = dP11 * pr21.Pi + P11 * d_projector(pr21, dP21.adjoint());
            }
            if (!x_side) {
                dT->push_back(dP11 - dP11Pi21);
                continue;
            }
            const CMat dDG2 = D.asDiagonal() * (E_[k] * DG2 + dG2_[k]);
            const CMat dP12 = dC1V_[k] * DG2 + C1V_ * dDG2 + dD12_[k];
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
    std::vector<double> grid;
    const int N = p.grid_points;
    for (int i = 0; i < N; ++i) grid.push_back(p.w_min * std::pow(p.w_max / p.w_min, static_cast<double>(i) / (N - 1)));
    // Every resonance and points at multiples of its half-width zeta w: the peaks are too narrow
    // (2 zeta w = 0.2 % of w for zeta = 0.001) for any practical log grid.
    for (const auto& [w, d] : T.resonances())
        for (double k : {0.0, -0.5, 0.5, -1.0, 1.0, -2.0, 2.0, -4.0, 4.0})
            if (w + k * d > 0.0) grid.push_back(w + k * d);
    for (double w : T.corners()) grid.push_back(w);
    std::sort(grid.begin(), grid.end());
    grid.erase(std::unique(grid.begin(), grid.end()), grid.end());
    Value out;
    auto sigma = [&](double w) { ++out.evaluations; return top_singular(T.at(w, nullptr)).sigma; };
    size_t best = 0;
    double best_sigma = -1.0;
    for (size_t i = 0; i < grid.size(); ++i) {
        const double s = sigma(grid[i]);
        if (s > best_sigma) { best_sigma = s; best = i; }
    }
    // Golden-section refinement of the peak between the neighbours of the best grid point.
    double a = best > 0 ? grid[best - 1] : grid[best] * 0.5;
    double b = best + 1 < grid.size() ? grid[best + 1] : grid[best] * 2.0;
    const double r = 0.5 * (std::sqrt(5.0) - 1.0);
    double c = b - r * (b - a), d = a + r * (b - a);
    double fc = sigma(c), fd = sigma(d);
    double w_best = grid[best];
    for (int it = 0; it < 200 && (b - a) > 1e-13 * b; ++it) {
        if (fc > fd) { b = d; d = c; fd = fc; c = b - r * (b - a); fc = sigma(c); }
        else { a = c; c = d; fc = fd; d = a + r * (b - a); fd = sigma(d); }
    }
    const double w_gs = fc > fd ? c : d;
    if (std::max(fc, fd) > best_sigma) { best_sigma = std::max(fc, fd); w_best = w_gs; }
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

struct Segment {
    double a = 0.0, b = 0.0;
    Vec kronrod;
    Vec difference;  // |Kronrod - Gauss| per component
    double error = 0.0;
};

}  // namespace

Value optimistic_h2sq(const OptimisticResponse& T, const Parameters& p, bool gradient) {
    using GK = boost::math::quadrature::gauss_kronrod<double, 15>;
    using G7 = boost::math::quadrature::gauss<double, 7>;
    const auto& x = GK::abscissa();
    const auto& wk = GK::weights();
    const auto& wg = G7::weights();
    Value out;
    // Breakpoints: each resonance and +-(1, 3, 10, 30) half-widths, the real poles, then the tail.
    std::vector<double> cuts{0.0};
    for (const auto& [w, d] : T.resonances())
        for (double k : {0.0, -1.0, 1.0, -3.0, 3.0, -10.0, 10.0, -30.0, 30.0})
            if (w + k * d > 0.0) cuts.push_back(w + k * d);
    for (double w : T.corners()) cuts.push_back(w);
    std::sort(cuts.begin(), cuts.end());
    cuts.erase(std::unique(cuts.begin(), cuts.end()), cuts.end());
    const double w_tail = 2.0 * std::max(1.0, cuts.back());
    cuts.push_back(w_tail);
    // Interval [a, b] of the finite part, or the tail (a, b) in u with w = w_tail / u, u in (0, 1].
    auto rule = [&](double a, double b, bool tail, Segment& s) {
        const double c = 0.5 * (a + b), h = 0.5 * (b - a);
        auto f = [&](double t) {
            ++out.evaluations;
            if (!tail) return integrand(T, t, gradient);
            const double w = w_tail / t;
            return Vec(integrand(T, w, gradient) * (w_tail / (t * t)));
        };
        const Vec f0 = f(c);
        Vec K = wk[0] * f0, G = wg[0] * f0;
        for (size_t i = 1; i < x.size(); ++i) {
            const Vec fs = f(c + h * x[i]) + f(c - h * x[i]);
            K += wk[i] * fs;
            if (i % 2 == 0) G += wg[i / 2] * fs;  // the 7-point Gauss nodes are the even ones
        }
        s.a = a;
        s.b = b;
        s.kronrod = h * K;
        s.difference = h * (K - G).cwiseAbs();
    };
    struct Job {
        Segment s;
        bool tail;
        bool operator<(const Job& o) const { return s.error < o.s.error; }
    };
    std::vector<Job> first;
    for (size_t i = 0; i + 1 < cuts.size(); ++i) {
        first.push_back({{}, false});
        rule(cuts[i], cuts[i + 1], false, first.back().s);
    }
    first.push_back({{}, true});
    rule(0.0, 1.0, true, first.back().s);
    Vec total = Vec::Zero(first.front().s.kronrod.size());
    for (const Job& j : first) total += j.s.kronrod;
    // Each component's error is measured relative to its own integral (the gradient entries may
    // differ from J by orders of magnitude), floored at 1e-6 of J for components near zero.
    Vec scale = total.cwiseAbs().cwiseMax(1e-6 * std::abs(total[0])).cwiseMax(1e-300);
    auto error_of = [&](const Segment& s) { return s.difference.cwiseQuotient(scale).maxCoeff(); };
    std::priority_queue<Job> queue;
    double error = 0.0;
    for (Job& j : first) {
        j.s.error = error_of(j.s);
        error += j.s.error;
        queue.push(j);
    }
    // Global adaptivity (QUADPACK qag style): bisect the worst segment until the summed relative
    // error estimate is below the tolerance.
    int splits = 0;
    while (error > p.h2_tolerance && splits < 5000) {
        const Job worst = queue.top();
        queue.pop();
        total -= worst.s.kronrod;
        error -= worst.s.error;
        const double m = 0.5 * (worst.s.a + worst.s.b);
        for (const auto& [a, b] : {std::pair{worst.s.a, m}, std::pair{m, worst.s.b}}) {
            Job j{{}, worst.tail};
            rule(a, b, worst.tail, j.s);
            j.s.error = error_of(j.s);
            total += j.s.kronrod;
            error += j.s.error;
            queue.push(j);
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
