// hinf_common, the AREs: the scaled plant (4.78)-(4.82), X and Y of (4.23)-(4.24) at one gamma
// (diagonal (4.83)-(4.84) or exact, SLICOT SB02OD) with every condition of Sec. 4.1.2, and their
// derivatives (5.30)-(5.33).
#include "hinf.hpp"
#include "hinf_internal.hpp"

#include "flexloc/control.hpp"
#include "flexloc/errors.hpp"
#include "flexloc/modal.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <fmt/format.h>

#include <cmath>
#include <complex>
#include <limits>
#include <optional>
#include <string>
#include <utility>

namespace flexloc::hinf {

namespace {

// X >= 0 as every verdict and the final design judge it: the smallest eigenvalue of the symmetric
// M against its largest |lambda|. Why 1e-6 relative: along gamma the stabilizing solution grows
// monotonically as gamma falls (dX/dgamma <= 0, X >= X_H2 >= 0) until it blows up through a
// singular U1 and comes back indefinite with a large negative eigenvalue; a genuine failure is
// never a tiny one. Tiny negative eigenvalues are roundoff in a near-null direction: -1.7e-9
// relative on the Sec. 6.1 beam at noise 1e-5 near (0.503, 0.498), which with the old -1e-9
// bound made Y >= 0 "active" at 2.71185 while a design reaches ||T_zw|| = 2.70925.
struct SymmetricSpectrum {
    double smallest = 0.0, scale = 0.0;
    bool nonnegative() const { return !(smallest < -1e-6 * scale); }
};
SymmetricSpectrum symmetric_spectrum(const Mat& M) {
    const Vec ev = Eigen::SelfAdjointEigenSolver<Mat>(M, Eigen::EigenvaluesOnly).eigenvalues();
    return {ev[0], std::max(ev.cwiseAbs().maxCoeff(), std::numeric_limits<double>::min())};
}

}  // namespace

namespace detail {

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

// A start for control::refine_care from a solution X of A'X + XA - X G X + Q = 0 (G = P P' - N N')
// whose closed loop A_c = A - G X has one real eigenvalue or one complex pair mu on the wrong
// side (plate_6_2's filter ARE: SB02OD's Y has 0.2127 +- 523.6i in extended precision): with
// A_c' V = V M for that pair (V real, n x k, k = 1 or 2), X + V Z^-1 V' with Z M + M'Z = V'GV
// solves the same equation when X does and moves the pair to -mu, leaving the other eigenvalues
// of A_c as they are (A_c'D + D A_c - D G D = 0 for D = V Z^-1 V'; the standard construction of
// the other ARE solutions from invariant subspaces). One n x n eigenproblem in long double
// instead of the 2n Hamiltonian of control::care_long_double. Empty when the wrong-side
// eigenvalues are not one real eigenvalue or one pair.
Mat mirrored_start(const Mat& A, const Mat& P, const Mat& N, const Mat& X) {
    using LMat = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;
    const LMat p = P.cast<long double>(), x = X.cast<long double>();
    LMat G = p * p.transpose();
    if (N.size() > 0) G -= LMat(N.cast<long double>()) * N.cast<long double>().transpose();
    const Eigen::EigenSolver<LMat> es(LMat(A.cast<long double>() - G * x).transpose(), true);
    if (es.info() != Eigen::Success) return Mat();
    Eigen::Index wrong = -1, count = 0;
    for (Eigen::Index i = 0; i < es.eigenvalues().size(); ++i)
        if (!(es.eigenvalues()[i].real() < 0.0L)) {
            ++count;
            if (es.eigenvalues()[i].imag() >= 0.0L) wrong = i;
        }
    const std::complex<long double> mu = wrong >= 0 ? es.eigenvalues()[wrong] : 0.0L;
    const Eigen::Index k = mu.imag() > 0.0L ? 2 : 1;
    if (wrong < 0 || count != k) return Mat();
    // A_c'(v_r + i v_i) = (alpha + i beta)(v_r + i v_i): A_c' [v_r v_i] = [v_r v_i] [alpha beta; -beta alpha].
    const Eigen::Matrix<std::complex<long double>, Eigen::Dynamic, 1> v = es.eigenvectors().col(wrong);
    LMat V(x.rows(), k), M(k, k);
    V.col(0) = v.real();
    if (k == 2) {
        V.col(1) = v.imag();
        M << mu.real(), mu.imag(), -mu.imag(), mu.real();
    } else {
        M << mu.real();
    }
    // Z M + M'Z = V'GV as a k^2 x k^2 linear system (column-major vec).
    const LMat Gv = V.transpose() * G * V;
    const LMat I = LMat::Identity(k, k);
    LMat K(k * k, k * k);
    for (Eigen::Index i = 0; i < k; ++i)
        for (Eigen::Index j = 0; j < k; ++j)
            K.block(i * k, j * k, k, k) = M(j, i) * I + (i == j ? LMat(M.transpose()) : LMat::Zero(k, k));
    const Eigen::FullPivLU<LMat> lu(K);
    if (!lu.isInvertible()) return Mat();
    const Eigen::Matrix<long double, Eigen::Dynamic, 1> z = lu.solve(Eigen::Map<const Eigen::Matrix<long double, Eigen::Dynamic, 1>>(Gv.data(), k * k));
    LMat Z = Eigen::Map<const LMat>(z.data(), k, k);
    Z = (0.5L * (Z + Z.transpose())).eval();
    const Eigen::FullPivLU<LMat> z_lu(Z);
    if (!z_lu.isInvertible()) return Mat();
    const LMat D = V * z_lu.inverse() * V.transpose();
    return (x + 0.5L * (D + D.transpose())).cast<double>();
}

bool x_from_hamiltonian(const ScaledPlant& s, double gamma, Mat& X) {
    try {
        const Mat G = s.B2.value * s.B2.value.transpose() - s.B1.value * s.B1.value.transpose() / (gamma * gamma);
        X = control::care(s.A.value, Mat(0.5 * (G + G.transpose())), s.C1.value.transpose() * s.C1.value);
    } catch (const NumericalError&) {
        return false;  // no stabilizing solution found by SB02MD: SB02OD decides
    }
    return true;
}

bool x_from_balanced_hamiltonian(const ScaledPlant& s, double gamma, Mat& X) {
    try {
        const Mat G = s.B2.value * s.B2.value.transpose() - s.B1.value * s.B1.value.transpose() / (gamma * gamma);
        // The default margin factor (100), the one SB02MD's solution is judged by in control::care.
        X = control::care_balanced_hamiltonian(s.A.value, G, s.C1.value.transpose() * s.C1.value);
    } catch (const NumericalError&) {
        return false;  // none found: SB02MD, then SB02OD decide
    }
    return true;
}

bool balanced_x_first(const ScaledPlant& s) { return 2 * s.A.value.rows() < balanced_x_first_below; }

bool x_start(const ScaledPlant& s, double gamma, Mat& X) {
    if (balanced_x_first(s)) return x_from_balanced_hamiltonian(s, gamma, X) || x_from_hamiltonian(s, gamma, X);
    return x_from_hamiltonian(s, gamma, X) || x_from_balanced_hamiltonian(s, gamma, X);
}

namespace {
thread_local AcceptanceResiduals current_acceptance;  // per thread: a test's override stays in its thread
}  // namespace

const AcceptanceResiduals& acceptance_residuals() { return current_acceptance; }

AcceptanceResidualsOverride::AcceptanceResidualsOverride(AcceptanceResiduals replacement) : saved_(current_acceptance) {
    current_acceptance = replacement;
}

AcceptanceResidualsOverride::~AcceptanceResidualsOverride() { current_acceptance = saved_; }

namespace {

// Newton (control::refine_care) on A'X + XA - X (P P' - N N') X + M M' = 0 from `start`, accepted
// when it starts stabilizing, reaches a relative residual below acceptance_residuals().newton and
// X >= 0 (the rule of symmetric_spectrum); the refused result is kept for solve's fallbacks.
NewtonFromStart refined_from(const Mat& A, const Mat& P, const Mat& N, const Mat& M, Mat start) {
    NewtonFromStart r{std::move(start), {}, false};
    r.newton = control::refine_care(A, P, N, M, r.start);
    r.accepted = r.newton.start_stabilizing && r.newton.residual < acceptance_residuals().newton &&
                 symmetric_spectrum(r.newton.X).nonnegative();
    return r;
}

NewtonFromStart refined_x_from(const ScaledPlant& s, double gamma, Mat start) {
    return refined_from(s.A.value, s.B2.value, s.B1.value / gamma, s.C1.value.transpose(), std::move(start));
}

}  // namespace

NewtonFromStart refined_x_from_sb02md(const ScaledPlant& s, double gamma) {
    Mat start;
    if (!x_from_hamiltonian(s, gamma, start)) return {};
    return refined_x_from(s, gamma, std::move(start));
}

NewtonFromStart refined_x_from_x_start_solvers(const ScaledPlant& s, double gamma) {
    // The two Hamiltonian solvers in x_start's order; Newton from the second where the first
    // has no start or Newton from it is refused, the first's result kept when both are refused.
    const bool balanced_first = balanced_x_first(s);
    auto first = balanced_first ? x_from_balanced_hamiltonian : x_from_hamiltonian;
    auto second = balanced_first ? x_from_hamiltonian : x_from_balanced_hamiltonian;
    Mat start;
    if (first(s, gamma, start)) {
        NewtonFromStart from_first = refined_x_from(s, gamma, std::move(start));
        if (from_first.accepted) return from_first;
        Mat other;
        if (second(s, gamma, other)) {
            NewtonFromStart from_second = refined_x_from(s, gamma, std::move(other));
            if (from_second.accepted) return from_second;
            // Both refused: the one final_fallback would keep (its first rule), if only the
            // second passes it.
            auto usable = [](const NewtonFromStart& r) {
                return r.newton.start_stabilizing && r.newton.residual < acceptance_residuals().repaired &&
                       symmetric_spectrum(r.newton.X).nonnegative();
            };
            if (!usable(from_first) && usable(from_second)) return from_second;
        }
        return from_first;
    }
    if (!second(s, gamma, start)) return {};
    return refined_x_from(s, gamma, std::move(start));
}

bool y_from_balanced_hamiltonian(const ScaledPlant& s, double gamma, Mat& Y) {
    const Mat &B1 = s.B1.value, &C1 = s.C1.value, &C2 = s.C2.value;
    try {
        const Mat G = C2.transpose() * C2 - C1.transpose() * C1 / (gamma * gamma);
        // margin_factor 1 as SB02OD's filter verdict (the slow pole near the rate sensors' zero).
        // (care_balanced_hamiltonian symmetrizes G itself.)
        Y = control::care_balanced_hamiltonian(s.A.value.transpose(), G, B1 * B1.transpose(), 1.0);
    } catch (const NumericalError&) {
        return false;  // no stabilizing solution found: SB02OD decides
    }
    return true;
}

NewtonFromStart refined_y_from_balanced_hamiltonian(const ScaledPlant& s, double gamma) {
    Mat start;
    if (!y_from_balanced_hamiltonian(s, gamma, start)) return {};
    return refined_from(s.A.value.transpose(), s.C2.value.transpose(), s.C1.value.transpose() / gamma, s.B1.value, std::move(start));
}

}  // namespace detail

using detail::mirrored_start;
using detail::refined_x_from_x_start_solvers;
using detail::x_start;
using detail::y_from_balanced_hamiltonian;
using detail::refined_y_from_balanced_hamiltonian;
using detail::spectral_radius;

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

namespace {

// X >= 0 (or Y) judged by symmetric_spectrum's rule on M; false with `c` naming it otherwise.
bool nonnegative_or_named(const Mat& M, const char* kind, double gamma, Check& c) {
    const SymmetricSpectrum spectrum = symmetric_spectrum(M);  // its rule: symmetric_spectrum's comment
    if (spectrum.nonnegative()) return true;
    c.kind = kind;
    c.message = fmt::format("{} >= 0 fails at gamma = {:.8g}: smallest eigenvalue {:.3g} (largest |lambda| {:.3g})",
                            kind[0] == 'x' ? "X_inf" : "Y_inf", gamma, spectrum.smallest, spectrum.scale);
    return false;
}

}  // namespace

namespace detail {

// The final design's solution where Newton from the Hamiltonian start was refused (or there is
// none): first the Hamiltonian start's repairs, each kept only at acceptance_residuals().repaired
// and X >= 0 (the refused Newton result itself, no second Newton from the same start; Newton from
// the mirrored start where the start is not stabilizing; Newton from the long-double
// Hamiltonian); then, last, SB02OD's solution with the checks and repairs it had before the
// Hamiltonian starts (X >= 0 on the unrefined solution; Newton kept when it starts stabilizing,
// else the mirror, else the long-double Hamiltonian). False with `c` naming the starts tried.
bool final_fallback(const FinalAre& are, double gamma, detail::NewtonFromStart hamiltonian, Mat& X, Check& c) {
    const double repaired = detail::acceptance_residuals().repaired;
    // SB02OD's tier as before the Hamiltonian starts: its mirror held to this bar, not to the
    // (test-adjustable) `repaired`.
    constexpr double sb02od_mirror_residual = 1e-10;
    auto kept = [](const control::CareRefinement& f, double bar) {
        return f.start_stabilizing && f.residual < bar && symmetric_spectrum(f.X).nonnegative();
    };
    // The repair of a start whose closed loop has one wrong-side eigenvalue or pair: it counts only
    // where Newton from it reaches the residual the long-double Hamiltonian's solution is held to.
    auto from_mirror = [&](const Mat& start, double bar, control::CareRefinement& f) {
        const Mat mirrored = mirrored_start(are.A, are.P, are.N, start);
        if (mirrored.size() == 0) return false;
        control::CareRefinement m = control::refine_care(are.A, are.P, are.N, are.M, mirrored);
        if (!(m.start_stabilizing && m.residual < bar)) return false;
        f = std::move(m);
        return true;
    };
    // The long-double Hamiltonian does not depend on the start: solved at most once.
    bool long_double_tried = false;
    std::optional<control::CareRefinement> long_double;
    std::string long_double_failure;
    auto from_long_double = [&]() -> const control::CareRefinement* {
        if (!long_double_tried) {
            long_double_tried = true;
            try {
                long_double = control::refine_care(are.A, are.P, are.N, are.M,
                                                   control::care_long_double(are.A, are.B, are.Q, are.R, Mat(), 1.0));
            } catch (const NumericalError& e) {
                long_double_failure = e.what();
            }
        }
        return long_double ? &*long_double : nullptr;
    };
    const bool hamiltonian_tried = hamiltonian.start.size() > 0;
    if (hamiltonian_tried) {
        if (kept(hamiltonian.newton, repaired)) {
            X = std::move(hamiltonian.newton.X);
            return true;
        }
        control::CareRefinement f;
        if (!hamiltonian.newton.start_stabilizing && from_mirror(hamiltonian.start, repaired, f) && symmetric_spectrum(f.X).nonnegative()) {
            X = std::move(f.X);
            return true;
        }
        const control::CareRefinement* ld = from_long_double();
        if (ld && kept(*ld, repaired)) {
            X = ld->X;
            return true;
        }
    }
    // SB02OD, the last resort; the messages name every start tried and why it was refused.
    std::string tried;
    if (hamiltonian_tried) {
        const control::CareRefinement& h = hamiltonian.newton;
        tried = fmt::format("Newton from the Hamiltonian's solution refused ({}, relative residual {:.3g}){}; ",
                            h.start_stabilizing ? "start stabilizing" : "start not stabilizing", h.residual,
                            h.start_stabilizing ? "" : ", its mirror refused or not applicable");
        if (long_double)
            tried += fmt::format("Newton from the long-double Hamiltonian refused ({}, relative residual {:.3g}); ",
                                 long_double->start_stabilizing ? "start stabilizing" : "start not stabilizing",
                                 long_double->residual);
        else
            tried += fmt::format("the long-double Hamiltonian: {}; ", long_double_failure);
    }
    Mat sb02od;
    try {
        sb02od = control::care(are.A, are.B, are.Q, are.R, Mat(), are.sb02od_margin_factor);
    } catch (const NumericalError& e) {
        c.kind = are.kind;
        c.message = fmt::format("{} at gamma = {:.8g}: {}SB02OD: {} [{}]", are.label, gamma, tried, e.what(), e.condition());
        return false;
    }
    if (!nonnegative_or_named(sb02od, are.psd_kind, gamma, c)) return false;
    control::CareRefinement f = control::refine_care(are.A, are.P, are.N, are.M, sb02od);
    if (!f.start_stabilizing) from_mirror(sb02od, sb02od_mirror_residual, f);
    if (!f.start_stabilizing) {
        const control::CareRefinement* ld = from_long_double();
        if (!ld) {
            c.kind = are.kind;
            c.message = fmt::format("{} at gamma = {:.8g}: {}SB02OD's solution is not stabilizing in extended precision "
                                    "and the long-double Hamiltonian gives none: {}",
                                    are.label, gamma, tried, long_double_failure);
            return false;
        }
        // Refused above (a Hamiltonian start existed): the same result is not accepted here by
        // SB02OD's weaker rule.
        if (!ld->start_stabilizing || (hamiltonian_tried && !kept(*ld, repaired))) {
            c.kind = are.kind;
            c.message = fmt::format("{} at gamma = {:.8g}: {}SB02OD's solution is not stabilizing in extended precision "
                                    "(nor its mirror), and Newton from the long-double Hamiltonian is {}",
                                    are.label, gamma, tried,
                                    ld->start_stabilizing ? "refused (see above)" : "not stabilizing either");
            return false;
        }
        f = *ld;
    }
    X = std::move(f.X);
    return true;
}

}  // namespace detail

using detail::FinalAre;
using detail::final_fallback;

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
        Mat By(n, s.C2_unscaled.rows() + nz);
        By << s.C2_unscaled.transpose(), s.C1.value.transpose();
        const Mat Ry = block_diag(s.R2, -g2 * Mat::Identity(nz, nz));
        if (accuracy == Accuracy::verdict) {
            // A verdict's X from the diagonally balanced Hamiltonian (control::care_balanced_hamiltonian),
            // SB02MD's where it finds none (R = diag(I, -gamma^2 I) is well conditioned here; the
            // other order from 2n = detail::balanced_x_first_below on, where both run DGEES;
            // detail::x_start), Y from the balanced Hamiltonian; SB02OD's where those have none,
            // which names the failure. All unrefined.
            if (!x_start(s, gamma, out.X)) try {
                out.X = control::care(A, Bx, s.C1.value.transpose() * s.C1.value, Rx, Mat());
            } catch (const NumericalError& e) {
                c.kind = "x_are";
                c.message = fmt::format("X-ARE (4.23) at gamma = {:.8g}: {} [{}]", gamma, e.what(), e.condition());
                return c;
            }
            if (!y_from_balanced_hamiltonian(s, gamma, out.Y)) try {
                // margin_factor 1: with tiny sensor noise the filter has huge low-rank gains and a true
                // pole near the rate sensors' zero at s = 0 (about -5e-6 on the Sec. 6.1 beam); care
                // judges it on SB02OD's pencil spectrum, at eps times the pencil's size.
                out.Y = control::care(A.transpose(), By, s.B1.value * s.B1.value.transpose(), Ry, Mat(), 1.0);
            } catch (const NumericalError& e) {
                c.kind = "y_are";
                c.message = fmt::format("Y-ARE (4.24) at gamma = {:.8g}: {} [{}]", gamma, e.what(), e.condition());
                return c;
            }
            // X, Y >= 0 on the unrefined solutions.
            if (!nonnegative_or_named(out.X, "x_psd", gamma, c) || !nonnegative_or_named(out.Y, "y_psd", gamma, c)) return c;
        } else {
            // The final design's X and Y by Newton in extended precision from the unrefined
            // solutions the verdicts' Hamiltonian solvers give at this gamma (no verdict runs at
            // gamma_factor * gamma_min or the Illinois gammas): detail::refined_x_from_x_start_solvers
            // (Newton from the other Hamiltonian solver as the second start) and
            // detail::refined_y_from_balanced_hamiltonian,
            // taken as they are where Newton is accepted (residual below 1e-12 and X >= 0, judged
            // there). Where it is refused, final_fallback: the refused result and the start's
            // repairs, and last SB02OD's solution with its repairs.
            // Why Newton at all: SB02OD's filter solution at sensor noise 1e-5 has a residual of
            // 1e-11..3e-6 relative to the ARE's terms, varying from point to point; it moved the
            // filter's slow pole (at (0.15, 0.8): -6.6e-6 instead of -7.5e-5, J 4e-4 too high) and
            // put ~1e-6 relative noise into J (hinf_exact/README.md); X, Y feed J, the gradient and
            // the coupling root-finder from here. Where SB02OD's solution is not stabilizing in
            // extended precision (its slow pole on the wrong side: +3e-6 at a point next to
            // (0.15, 0.8) on the beam), the ARE is solved again from the Hamiltonian in long double.
            // X >= 0 of SB02OD's start is judged on the unrefined solution: after it the refined Y's
            // near-null direction (smallest eigenvalue ~1e-14 of the largest on the Sec. 6.1 beam)
            // could come out at -7e-6 relative at sensor noise 1e-5, contradicting the bisection's
            // verdict at the same gamma.
            detail::NewtonFromStart x = refined_x_from_x_start_solvers(s, gamma);
            if (x.accepted) {
                out.X = std::move(x.newton.X);
            } else {
                const Mat N = s.B1.value / gamma, M = s.C1.value.transpose(), Q = s.C1.value.transpose() * s.C1.value;
                const FinalAre are{"x_are", "x_psd", "X-ARE (4.23)", A, s.B2.value, N, M, Bx, Q, Rx, 100.0};
                if (!final_fallback(are, gamma, std::move(x), out.X, c)) return c;
            }
            detail::NewtonFromStart y = refined_y_from_balanced_hamiltonian(s, gamma);
            if (y.accepted) {
                out.Y = std::move(y.newton.X);
            } else {
                const Mat At = A.transpose(), P = s.C2.value.transpose(), N = s.C1.value.transpose() / gamma,
                          Q = s.B1.value * s.B1.value.transpose();
                // SB02OD's margin factor 1 as in the verdict above (the filter's slow pole).
                const FinalAre are{"y_are", "y_psd", "Y-ARE (4.24)", At, P, N, s.B1.value, By, Q, Ry, 1.0};
                if (!final_fallback(are, gamma, std::move(y), out.Y, c)) return c;
            }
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

}  // namespace flexloc::hinf
