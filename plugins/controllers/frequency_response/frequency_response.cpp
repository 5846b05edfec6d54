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

// P = Q R for a tall P of full column rank by Gram-Schmidt with one reorthogonalization ("twice
// is enough": Q is orthonormal to roundoff for any condition number below ~1/eps), then the
// orthogonal projector Pi = P P^+ = Q Q* onto range(P) and P^+ = R^-1 Q*. No normal equations:
// with a sensor-noise weight of 1e-5 P21 P21* is nearly singular. Allocates only to size the
// outputs.
template <class Derived>
void project(const Eigen::MatrixBase<Derived>& P, CMat& Q, CMat& R, CMat& Pi, CMat& pinv) {
    // Plain loops: the matrices have a few rows and one to three columns, where the set-up of
    // Eigen's vectorized reductions costs more than the arithmetic.
    const Eigen::Index r = P.rows(), m = P.cols();
    Q = P;
    R.setZero(m, m);
    cd* q = Q.data();
    for (Eigen::Index j = 0; j < m; ++j) {
        cd* qj = q + j * r;
        for (int pass = 0; pass < 2; ++pass)
            for (Eigen::Index i = 0; i < j; ++i) {
                const cd* qi = q + i * r;
                cd c = 0.0;  // q_i* q_j
                for (Eigen::Index l = 0; l < r; ++l) c += std::conj(qi[l]) * qj[l];
                R(i, j) += c;
                for (Eigen::Index l = 0; l < r; ++l) qj[l] -= c * qi[l];
            }
        double squared = 0.0;
        for (Eigen::Index l = 0; l < r; ++l) squared += std::norm(qj[l]);
        const double norm = std::sqrt(squared);
        if (!(norm > 0.0))
            throw NumericalError("mnrd_rank_deficient", "MNRD: P12 or P21 lost rank at a frequency (a zero control or sensor-noise weight?)");
        R(j, j) = norm;
        for (Eigen::Index l = 0; l < r; ++l) qj[l] /= norm;
    }
    Pi.resize(r, r);
    for (Eigen::Index b = 0; b < r; ++b)
        for (Eigen::Index a = b; a < r; ++a) {
            cd sum = 0.0;
            for (Eigen::Index i = 0; i < m; ++i) sum += q[a + i * r] * std::conj(q[b + i * r]);
            Pi(a, b) = sum;
            Pi(b, a) = std::conj(sum);
        }
    pinv.resize(m, r);
    for (Eigen::Index i = m - 1; i >= 0; --i) {  // back substitution R pinv = Q*
        const double inverse = 1.0 / R(i, i).real();  // R's diagonal is real
        for (Eigen::Index l = 0; l < r; ++l) {
            cd x = std::conj(q[l + i * r]);
            for (Eigen::Index j = i + 1; j < m; ++j) x -= R(i, j) * pinv(j, l);
            pinv(i, l) = x * inverse;
        }
    }
}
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
// [a b; c d] of complex copies; an empty block (a missing or zero derivative) is zero.
CMat blocks(const Mat& a, const Mat& b, const Mat& c, const Mat& d, Eigen::Index r1, Eigen::Index r2, Eigen::Index c1, Eigen::Index c2) {
    CMat r = CMat::Zero(r1 + r2, c1 + c2);
    if (a.size()) r.topLeftCorner(r1, c1) = complex_of(a);
    if (b.size()) r.topRightCorner(r1, c2) = complex_of(b);
    if (c.size()) r.bottomLeftCorner(r2, c1) = complex_of(c);
    if (d.size()) r.bottomRightCorner(r2, c2) = complex_of(d);
    return r;
}
Eigen::Map<const Eigen::VectorXcd> vec(const CMat& m) { return {m.data(), m.size()}; }

// Re <a, b> = Re (a* b) over the entries.
template <class DA, class DB>
double re_inner(const Eigen::MatrixBase<DA>& a, const Eigen::MatrixBase<DB>& b) {
    return a.real().cwiseProduct(b.real()).sum() + a.imag().cwiseProduct(b.imag()).sum();
}

}  // namespace

PlantResponse::PlantResponse(const GeneralizedPlant& g, bool derivatives, Part part)
    : part_(part), x_side_(part != Part::full_control), y_side_(part != Part::full_information) {
    const Mat& A = g.A.value;
    const int n = g.states();
    nw_ = static_cast<int>(g.B1.value.cols());
    nu_ = static_cast<int>(g.B2.value.cols());
    ne_ = static_cast<int>(g.C1.value.rows());
    ny_ = static_cast<int>(g.C2.value.rows());
    const Eigen::EigenSolver<Mat> es(A);
    if (es.info() != Eigen::Success) throw NumericalError("mnrd_eigen_failed", "MNRD: eigen-decomposition of A failed");
    lambda_ = es.eigenvalues();
    const CMat V = es.eigenvectors();
    const Eigen::PartialPivLU<CMat> Vlu(V);
    const double cond = 1.0 / std::max(1e-300, Vlu.rcond());
    if (!(cond < 1e12))
        throw NumericalError("mnrd_defective_a", fmt::format("MNRD: A is (nearly) defective, eigenvector condition {:.3g}", cond));
    // The forward-mode `at` (the reference; peak and singular_value_at, shared with hinf_common,
    // keep its numerics): C V, V^-1 B and D per block.
    C1V_ = complex_of(g.C1.value) * V;
    C2V_ = complex_of(g.C2.value) * V;
    G1_ = Vlu.solve(complex_of(g.B1.value));
    G2_ = Vlu.solve(complex_of(g.B2.value));
    D11_ = complex_of(g.D11.value);
    D12_ = complex_of(g.D12.value);
    D21_ = complex_of(g.D21.value);
    const Mat none;
    CV_ = blocks(g.C1.value, none, g.C2.value, none, ne_, ny_, n, 0) * V;
    G_ = Vlu.solve(blocks(g.B1.value, g.B2.value, none, none, n, 0, nw_, nu_));
    const CMat Dst = blocks(g.D11.value, g.D12.value, g.D21.value, none, ne_, ny_, nw_, nu_);
    Dvec_ = vec(Dst);
    const Eigen::Index q = Dst.size();
    // vec(c g^T) for column c of CV and row g of G: the Kronecker product g (x) c.
    // vec(C_:i Gm_j:) (Kronecker product).
    auto outer_pair = [&](const CMat& C, const CMat& Gm, int i, int j) {
        Eigen::VectorXcd r(q);
        for (Eigen::Index c = 0; c < Gm.cols(); ++c) r.segment(c * C.rows(), C.rows()) = Gm(j, c) * C.col(i);
        return r;
    };
    auto outer_column = [&](const CMat& C, const CMat& Gm, int i) { return outer_pair(C, Gm, i, i); };
    // Terms: each conjugate pair once (Eigen lists lambda, conj(lambda) with exactly conjugate
    // eigenvectors), each real pole alone.
    std::vector<bool> used(n, false);
    for (int i = 0; i < n; ++i) {
        if (used[i]) continue;
        used[i] = true;
        int partner = -1;
        if (lambda_[i].imag() != 0.0)
            for (int j = i + 1; j < n && partner < 0; ++j)
                if (!used[j] && lambda_[j] == std::conj(lambda_[i])) partner = j;
        if (partner >= 0) used[partner] = true;
        // The term's own column is the one with Im lambda >= 0 (a lone complex pole counts alone).
        if (partner >= 0 && lambda_[i].imag() < 0.0) terms_.push_back({partner, i});
        else terms_.push_back({i, partner});
    }
    const auto m = static_cast<Eigen::Index>(terms_.size());
    Kr_.resize(q, 2 * m);
    for (Eigen::Index t = 0; t < m; ++t) {
        const Eigen::VectorXcd c = outer_column(CV_, G_, terms_[t].first);
        Kr_.col(t) = c.real();
        Kr_.col(m + t) = c.imag();
    }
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
    auto zero = [](const Mat& d) { return d.size() == 0 || d.isZero(0.0); };
    Lr_ = Mat::Zero(nd_ * q, 2 * m);
    L2r_ = Mat::Zero(nd_ * q, 2 * m);
    dDvec_ = Eigen::VectorXcd::Zero(nd_ * q);
    for (int k = 0; k < nd_; ++k) {
        const Mat& dC1 = g.C1.d[k];
        const Mat& dC2 = g.C2.d[k];
        const Mat& dB1 = g.B1.d[k];
        const Mat& dB2 = g.B2.d[k];
        auto or_empty = [&](const Mat& d, auto&& make) { return zero(d) ? CMat() : make(complex_of(d)); };
        dC1V_.push_back(or_empty(dC1, [&](const CMat& d) -> CMat { return d * V; }));
        dC2V_.push_back(or_empty(dC2, [&](const CMat& d) -> CMat { return d * V; }));
        E_.push_back(or_empty(g.A.d[k], [&](const CMat& d) -> CMat { return Vlu.solve(CMat(d * V)); }));
        dG1_.push_back(or_empty(dB1, [&](const CMat& d) -> CMat { return Vlu.solve(d); }));
        dG2_.push_back(or_empty(dB2, [&](const CMat& d) -> CMat { return Vlu.solve(d); }));
        dD11_.push_back(or_empty(g.D11.d[k], [](const CMat& d) -> CMat { return d; }));
        dD12_.push_back(or_empty(g.D12.d[k], [](const CMat& d) -> CMat { return d; }));
        dD21_.push_back(or_empty(g.D21.d[k], [](const CMat& d) -> CMat { return d; }));
        // The stacked forms of the matrix-vector products.
        const CMat dCV = zero(dC1) && zero(dC2) ? CMat() : CMat(blocks(dC1, none, dC2, none, ne_, ny_, n, 0) * V);
        const CMat dG = zero(dB1) && zero(dB2) ? CMat() : CMat(Vlu.solve(blocks(dB1, dB2, none, none, n, 0, nw_, nu_)));
        if (!(zero(g.D11.d[k]) && zero(g.D12.d[k]) && zero(g.D21.d[k])))
            dDvec_.segment(k * q, q) = vec(blocks(g.D11.d[k], g.D12.d[k], g.D21.d[k], none, ne_, ny_, nw_, nu_));
        // The dA term CV D E D G: by partial fractions d_i d_j = (d_i - d_j) / (lambda_i - lambda_j)
        // it is linear in d, sum_i d_i vec(c_i h_i^T - f_i g_i^T) with h_i^T = sum_j Ehat_ij g_j^T,
        // f_i = sum_j c_j Ehat_ji, Ehat_ij = E_ij / (lambda_i - lambda_j), plus sum_i d_i^2 E_ii vec(c_i g_i^T).
        // Pairs closer than 1e-3 |lambda| (the repeated modes of a square plate) keep d_i d_j: split,
        // their two terms would cancel to a relative eps |jw - lambda| / |lambda_i - lambda_j|.
        CMat H, F;
        const CMat& E = E_.back();
        if (E.size()) {
            CMat Ehat = CMat::Zero(n, n);
            for (int i = 0; i < n; ++i)
                for (int j = 0; j < n; ++j) {
                    if (i == j) continue;
                    const cd gap = lambda_[i] - lambda_[j];
                    if (std::abs(gap) > 1e-3 * std::max(std::abs(lambda_[i]), std::abs(lambda_[j]))) Ehat(i, j) = E(i, j) / gap;
                    else if (E(i, j) != 0.0) close_.push_back({k, i, j, E(i, j) * outer_pair(CV_, G_, i, j)});
                }
            H = Ehat * G_;
            F = CV_ * Ehat;
            any_E_ = true;
        }
        for (Eigen::Index t = 0; t < m; ++t) {
            const int i = terms_[t].first;
            Eigen::VectorXcd c = Eigen::VectorXcd::Zero(q);
            if (dCV.size()) c += outer_column(dCV, G_, i);
            if (dG.size()) c += outer_column(CV_, dG, i);
            if (E.size()) c += outer_column(CV_, H, i) - outer_pair(F, G_, i, i);
            Lr_.block(k * q, t, q, 1) = c.real();
            Lr_.block(k * q, m + t, q, 1) = c.imag();
            if (E.size()) {
                const Eigen::VectorXcd c2 = E(i, i) * outer_column(CV_, G_, i);
                L2r_.block(k * q, t, q, 1) = c2.real();
                L2r_.block(k * q, m + t, q, 1) = c2.imag();
            }
        }
    }
    if (!any_E_) L2r_.resize(0, 0);
}

void PlantResponse::evaluate(double w, Point& p) const {
    // (jw I - A)^-1 = V diag(d) V^-1, d_i = 1 / (jw - lambda_i) = conj(z) / |z|^2.
    const Eigen::Index n = lambda_.size();
    p.D_.resize(n);
    for (Eigen::Index i = 0; i < n; ++i) {
        const cd z(-lambda_[i].real(), w - lambda_[i].imag());
        p.D_[i] = std::conj(z) / std::norm(z);
    }
    const auto m = static_cast<Eigen::Index>(terms_.size());
    p.u_.resize(2 * m);
    p.v_.resize(2 * m);
    for (Eigen::Index t = 0; t < m; ++t) {
        const cd di = p.D_[terms_[t].first], dj = terms_[t].second >= 0 ? p.D_[terms_[t].second] : cd(0.0);
        p.u_[t] = di.real() + dj.real();
        p.u_[m + t] = dj.imag() - di.imag();
        p.v_[t] = di.imag() + dj.imag();
        p.v_[m + t] = di.real() - dj.real();
    }
    p.re_.noalias() = Kr_ * p.u_;
    p.im_.noalias() = Kr_ * p.v_;
    p.P_.resize(ne_ + ny_, nw_ + nu_);
    for (Eigen::Index i = 0; i < p.P_.size(); ++i) p.P_.data()[i] = Dvec_[i] + cd(p.re_[i], p.im_[i]);
    const auto P11 = p.P_.topLeftCorner(ne_, nw_);
    // The rest are products of a few rows and columns: coefficient-based products, no GEMM packing.
    if (x_side_) project(p.P_.topRightCorner(ne_, nu_), p.Q12_, p.R12_, p.Pi12_, p.pinv12_);
    if (y_side_) {
        project(p.P_.bottomLeftCorner(ny_, nw_).adjoint(), p.Q21_, p.R21_, p.Pi21_, p.pinv21_);  // P21^+ P21 = projector onto range(P21*)
        p.M_.noalias() = P11.lazyProduct(p.Pi21_);
    } else {
        p.M_ = P11;
    }
    // T = P11 - Pi12 P11 Pi21 with Pi21 = I (full information) or Pi12 = I (full control).
    p.T_ = P11;
    if (x_side_) p.T_.noalias() -= p.Pi12_.lazyProduct(p.M_);
    else p.T_ -= p.M_;
}

void PlantResponse::contract(Point& p, const CMat& W, Eigen::Ref<Vec> g) const {
    // Re <W, dT> with <X, Y> = tr(X* Y), term by term of
    // dT = dP11 - dPi12 M - Pi12 dP11 Pi21 - Pi12 P11 dPi21 (M = P11 Pi21), and
    // Re <X, dPi> = Re <(I - Pi) (X + X*) (P^+)*, dP> for dPi = (I - Pi) dP P^+ + its adjoint, give
    // Re <W, dT> = Re <W11, dP11> + Re <W12, dP12> + Re <W21, dP21> with
    //   W11 = W - Pi12 W Pi21,
    //   W12 = -(I - Pi12) S (P12^+)*,  S = W M* + M W*,
    //   W21 = -P21^+' S' (I - Pi21),   S' = X + X*, X = P11* Pi12 W (P21^+' the pseudo-inverse of P21*),
    // i.e. Re <Wb, dP> with Wb = [W11 W12; W21 0]. vec dP_k (all k stacked) is Lr (u, v) + dD_k
    // plus, when A depends on x, L2r (u2, v2) and the nearly repeated pairs' d_i d_j terms.
    const auto P11 = p.P_.topLeftCorner(ne_, nw_);
    p.Wb_.setZero(ne_ + ny_, nw_ + nu_);
    auto W11 = p.Wb_.topLeftCorner(ne_, nw_);
    // PW = Pi12 W (or W), W11 = W - PW Pi21 (or W - PW).
    if (x_side_) p.PW_.noalias() = p.Pi12_.lazyProduct(W);
    else p.PW_ = W;
    W11 = W;
    if (y_side_) W11.noalias() -= p.PW_.lazyProduct(p.Pi21_);
    else W11 -= p.PW_;
    if (x_side_) {
        p.X_.noalias() = W.lazyProduct(p.M_.adjoint());
        p.S_ = p.X_ + p.X_.adjoint();
        p.X_ = p.S_;
        p.X_.noalias() -= p.Pi12_.lazyProduct(p.S_);  // (I - Pi12) S
        p.Wb_.topRightCorner(ne_, nu_).noalias() = -p.X_.lazyProduct(p.pinv12_.adjoint());
    }
    if (y_side_) {
        p.X_.noalias() = P11.adjoint().lazyProduct(p.PW_);
        p.S_ = p.X_ + p.X_.adjoint();
        p.X_ = p.S_;
        p.X_.noalias() -= p.S_.lazyProduct(p.Pi21_);  // S' (I - Pi21)
        p.Wb_.bottomLeftCorner(ny_, nw_).noalias() = -p.pinv21_.lazyProduct(p.X_);
    }
    const Eigen::Index q = p.Wb_.size();
    p.re_.noalias() = Lr_ * p.u_;  // Re and Im of vec(dP_k) - vec(dD_k), all k stacked
    p.im_.noalias() = Lr_ * p.v_;
    if (any_E_) {  // the d_i^2 terms of dA, in the same real pair form
        const auto m = static_cast<Eigen::Index>(terms_.size());
        p.u2_.resize(2 * m);
        p.v2_.resize(2 * m);
        for (Eigen::Index t = 0; t < m; ++t) {
            const cd di = p.D_[terms_[t].first], dj = terms_[t].second >= 0 ? p.D_[terms_[t].second] : cd(0.0);
            const cd di2 = di * di, dj2 = dj * dj;
            p.u2_[t] = di2.real() + dj2.real();
            p.u2_[m + t] = dj2.imag() - di2.imag();
            p.v2_[t] = di2.imag() + dj2.imag();
            p.v2_[m + t] = di2.real() - dj2.real();
        }
        p.re_.noalias() += L2r_ * p.u2_;
        p.im_.noalias() += L2r_ * p.v2_;
    }
    const auto wb = vec(p.Wb_);
    for (int k = 0; k < nd_; ++k)
        g[k] = wb.real().dot(p.re_.segment(k * q, q)) + wb.imag().dot(p.im_.segment(k * q, q)) + re_inner(wb, dDvec_.segment(k * q, q));
    for (const CloseTerm& c : close_) g[c.k] += (wb.dot(c.coefficient) * (p.D_[c.i] * p.D_[c.j])).real();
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
    // The value a peak is reported with: sigma_max of the forward-mode `at` (the numerics the
    // callers' results are pinned to, bit for bit).
    auto sigma = [&](double w) { ++out.evaluations; return top_singular(T.at(w, nullptr)).sigma; };
    // The grid's samples only locate the maxima: T from the allocation-free `evaluate` and its
    // sigma_max without singular vectors (one Point and one SVD reused over the grid), a third of
    // the reference's cost (beam_6_1: ~13 k against ~39 k instructions), equal to it to roundoff
    // (the projectors by Gram-Schmidt instead of Householder). Every value that can become the
    // peak is the reference's (below), so the peak is what sampling by `at` gives.
    PlantResponse::Point point;
    Eigen::JacobiSVD<CMat> values_only;
    auto located = [&](double w) {
        ++out.evaluations;
        T.evaluate(w, point);
        values_only.compute(point.T());
        return values_only.singularValues().size() ? values_only.singularValues()[0] : 0.0;
    };
    std::vector<double> samples(grid.size());
    double best_sample = -1.0;
    for (size_t i = 0; i < grid.size(); ++i) {
        samples[i] = located(grid[i]);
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
        const double sampled = sigma(grid[i]);  // the reference value at the located maximum
        if (sampled > best_sigma) { best_sigma = sampled; w_best = grid[i]; }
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
