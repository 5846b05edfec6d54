#include "coprime.hpp"

#include "flexloc/control.hpp"
#include "flexloc/double_double.hpp"
#include "flexloc/errors.hpp"
#include "flexloc/modal.hpp"

#include <Eigen/Eigenvalues>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <utility>

namespace flexloc::coprime {

namespace {

// The diagonals s, t of the diagonal solutions (4.71)-(4.72), with their derivatives: what
// diagonal_ares stores as n x n matrices and the diagonal design reads back (coprime::evaluate
// passes them on directly, without the 2 n_x dense diagonal matrices).
struct DiagonalAreSolutions {
    DVec s, t;
};

DiagonalAreSolutions diagonal_are_solutions(const GeneralizedPlant& plant, double alpha) {
    const DVec lc = diagonal_gramian(plant, plant.B2, true);
    const DVec lo = diagonal_gramian(plant, plant.C2, false);
    const int n = plant.states(), nd = plant.design_size();
    const double a2 = alpha * alpha;
    DiagonalAreSolutions are;
    Vec &s = are.s.value, &t = are.t.value;
    s.resize(n);
    t.resize(n);
    std::vector<Vec>& ds = are.s.d;
    std::vector<Vec>& dt = are.t.d;
    ds.assign(nd, Vec(n));
    dt.assign(nd, Vec(n));
    for (int i = 0; i < n; ++i) {
        // (4.71)-(4.72) in the cancellation-free form s = 2 l_o / (1 + q), t = 2 alpha^2 l_c / (1 + q),
        // q = sqrt(1 + 4 alpha^2 l_c l_o): equal to the printed roots, finite at l_c = 0 or l_o = 0.
        const double c = lc.value[i], o = lo.value[i];
        const double q = std::sqrt(1.0 + 4.0 * a2 * c * o);
        const bool reachable = c > 0.0;  // s_i does not enter the controller where B2's row is zero
        s[i] = reachable ? 2.0 * o / (1.0 + q) : 0.0;
        t[i] = 2.0 * a2 * c / (1.0 + q);
        for (int k = 0; k < nd; ++k) {
            const double dc = lc.d[k][i], dO = lo.d[k][i];
            const double dq = 2.0 * a2 * (dc * o + c * dO) / q;
            ds[k][i] = reachable ? 2.0 * dO / (1.0 + q) - 2.0 * o * dq / ((1.0 + q) * (1.0 + q)) : 0.0;
            dt[k][i] = 2.0 * a2 * dc / (1.0 + q) - 2.0 * a2 * c * dq / ((1.0 + q) * (1.0 + q));
        }
    }
    return are;
}

}  // namespace

AreSolutions diagonal_ares(const GeneralizedPlant& plant, double alpha) {
    const DiagonalAreSolutions diagonals = diagonal_are_solutions(plant, alpha);
    AreSolutions are;
    are.S.value = diagonals.s.value.asDiagonal();
    are.T.value = diagonals.t.value.asDiagonal();
    for (std::size_t k = 0; k < diagonals.s.d.size(); ++k) {
        are.S.d.push_back(diagonals.s.d[k].asDiagonal());
        are.T.d.push_back(diagonals.t.d[k].asDiagonal());
    }
    return are;
}

namespace {

// One Newton (Kleinman) step on A'X + XA - XGX + Q = 0 from the Schur-method solution:
// (A - G X)' D + D (A - G X) + Res(X) = 0, X <- X + D. The Schur solution carries ~1e-11 relative
// error on these lightly damped plants; one step brings it to rounding level, which the
// objective's finite-difference checks (and optimizers' line searches) can see.
Mat newton_refined_care(const Mat& A, const Mat& G, const Mat& Q, Mat X) {
    Mat residual = A.transpose() * X + X * A - X * G * X + Q;
    residual = (0.5 * (residual + residual.transpose())).eval();  // symmetric up to rounding
    const Mat Acl = A - G * X;
    X += control::lyapunov(Acl.transpose(), residual);
    return 0.5 * (X + X.transpose());
}

// Newton-Kleinman iteration on A'X + XA - X G X + Q = 0 from a stabilizing X: each step solves
// (A - G X)' E + E (A - G X) + Res(X) = 0 on its own real Schur form and sets X <- X + E;
// quadratic convergence in about four n-size Schur forms from the diagonal solutions. The
// fallback of control::care_simplified_newton (one Schur form for all steps) where its steps do
// not contract. Returns false (X unspecified) when an iterate is not stabilizing or it has not
// converged after `max_steps`: the caller then takes SB02MD.
bool newton_kleinman(const Mat& A, const Mat& G, const Mat& Q, Mat& X) {
    constexpr int max_steps = 12;
    try {
        for (int step = 0; step < max_steps; ++step) {
            const Mat GX = G * X;
            const Mat Acl = A - GX;
            const control::LyapunovSolver closed_loop(Acl);
            if (!(closed_loop.spectral_abscissa() < -100.0 * std::numeric_limits<double>::epsilon() * Acl.norm()))
                return false;
            Mat residual = A.transpose() * X;
            residual += residual.transpose().eval();
            residual.noalias() -= X * GX;
            residual += Q;
            residual = (0.5 * (residual + residual.transpose())).eval();
            const Mat E = closed_loop.solve_transposed(residual);
            X += E;
            X = (0.5 * (X + X.transpose())).eval();
            if (!X.allFinite()) return false;
            if (E.norm() <= 1e-12 * X.norm()) return true;
        }
    } catch (const NumericalError&) {
        // a non-finite iterate or a (nearly) singular Lyapunov equation: let SB02MD decide
    }
    return false;
}

// The stabilizing solution of A'X + XA - X B B' X + Q = 0 (G = B B') from the diagonal start X
// (empty: none): simplified Newton steps on one Schur form, else full Newton steps, else SB02MD
// with one Newton step. `closed_loop` factors the closed loop at the result; the result counts
// only if that is stable (a simplified-Newton result that is not goes to the next method).
// Throws NumericalError naming `which` when SB02MD fails.
template <class FactorClosedLoop>
Mat stabilizing_care(const Mat& A, const Mat& B, const Mat& Q, Mat X, const FactorClosedLoop& closed_loop,
                     std::shared_ptr<const control::LyapunovSolver>& factor, const char* which) {
    auto stable = [&](const Mat& solution) {
        try {
            factor = closed_loop(solution);
        } catch (const NumericalError&) {
            return false;
        }
        return factor->spectral_abscissa() < -100.0 * std::numeric_limits<double>::epsilon() * factor->matrix().norm();
    };
    if (X.size()) {
        Mat start = X;
        try {
            if (control::care_simplified_newton(A, B, Q, X) && stable(X)) return X;
        } catch (const NumericalError&) {
        }
        const Mat G = B * B.transpose();
        if (newton_kleinman(A, G, Q, start) && stable(start)) return start;
    }
    try {
        const Mat G = B * B.transpose();
        X = newton_refined_care(A, G, Q, control::care(A, G, Q));
    } catch (const NumericalError& e) {
        throw NumericalError(e.condition(), std::string(which) + e.what());
    }
    factor = closed_loop(X);
    return X;
}

}  // namespace

Mat control_gain(const Mat& B2, const Mat& S, double alpha_squared) { return alpha_squared * B2.transpose() * S; }

AreSolutions exact_ares(const GeneralizedPlant& plant, double alpha) {
    const Mat& A = plant.A.value;
    const Mat& B2 = plant.B2.value;
    const Mat& C2 = plant.C2.value;
    const double a2 = alpha * alpha;
    // control ARE (4.9): A'S + SA - S G S + C2'C2 = 0, G = a2 B2 B2' = (alpha B2)(alpha B2)';
    // filter ARE (4.10): AT + TA' - T Q T + G = 0, Q = C2'C2, solved transposed.
    const Mat G = a2 * B2 * B2.transpose();
    const Mat Q = C2.transpose() * C2;
    AreSolutions are;
    GeneralizedPlant value_only;
    value_only.A.value = A;
    value_only.B2.value = B2;
    value_only.C2.value = C2;
    value_only.blocks = plant.blocks;
    Mat S0, T0;
    try {
        const AreSolutions start = diagonal_ares(value_only, alpha);
        S0 = start.S.value;
        T0 = start.T.value;
    } catch (const NumericalError&) {
        // e.g. an undamped mode has no diagonal solution: SB02MD only
    }
    // The stable closed loops at the final S and T, factored once for (5.28)-(5.29) and all
    // design variables: A - G S as the observer closed loop forms it (A - B2 C_K, balanced as
    // there, so evaluate hands it on), and (A - T Q)' for the filter ARE (solved transposed).
    std::shared_ptr<const control::LyapunovSolver> lyapS, lyapT_transposed;
    const auto control_closed_loop = [&](const Mat& S) {
        const Mat B2_CK = B2 * control_gain(B2, S, a2);
        return std::make_shared<const control::LyapunovSolver>(A - B2_CK, control::Balancing::diagonal);
    };
    const auto filter_closed_loop = [&](const Mat& T) {
        return std::make_shared<const control::LyapunovSolver>((A - T * Q).transpose());
    };
    are.S.value = stabilizing_care(A, alpha * B2, Q, std::move(S0), control_closed_loop, lyapS, "control ARE (4.9): ");
    are.T.value =
        stabilizing_care(A.transpose(), C2.transpose(), G, std::move(T0), filter_closed_loop, lyapT_transposed,
                         "filter ARE (4.10): ");
    are.control_closed_loop = lyapS;
    const Mat& S = are.S.value;
    const Mat& T = are.T.value;
    // The right-hand sides of (5.28)-(5.29) are small sums of large, nearly cancelling terms on
    // lightly damped plants (A'S + SA is O(zeta), so S dG S ~ dQ): they are formed in
    // double-double (flexloc/double_double.hpp), which keeps dS and dT accurate to ~1e-9 instead
    // of ~1e-6 (long double did the same at ~8x the cost). S, T are exactly symmetric, so each
    // right-hand side is Y + Y' of one product sum Y:
    //   (5.28) dA'S + S dA - S dG S + dQ = Y + Y',  Y = dA' S - a2 (S dB2)(S B2)' + dC2' C2,
    //   (5.29) dA T + T dA' - T dQ T + dG = Y + Y', Y = dA T - (T dC2')(T C2')' + a2 dB2 B2'.
    using control::DoubleDoubleMat;
    const DoubleDoubleMat Sd{S, {}}, Td{T, {}};
    DoubleDoubleMat SB2, TC2t;
    if (plant.design_size() > 0) {
        control::double_double_product(S, {B2, {}}, SB2);
        control::double_double_product(T, {C2.transpose(), {}}, TC2t);
    }
    DoubleDoubleMat Y, V, P;
    Mat rhs;
    for (int k = 0; k < plant.design_size(); ++k) {
        const Mat& dA = plant.A.d[k];
        const Mat& dB2 = plant.B2.d[k];
        const Mat& dC2 = plant.C2.d[k];
        // (5.28): AclS' dS + dS AclS + dA'S + S dA - S dG S + dQ = 0
        control::double_double_product(dA.transpose(), Sd, Y);
        control::double_double_product(S, {dB2, {}}, V);
        control::double_double_product(V, control::transposed(SB2), P);
        control::add_to_double_double(Y, P, -a2);
        control::double_double_product(dC2.transpose(), {C2, {}}, P);
        control::add_to_double_double(Y, P);
        control::symmetric_residual(Y, {}, rhs);
        are.S.d.push_back(lyapS->solve_transposed(rhs));
        // (5.29): AclT dT + dT AclT' + dA T + T dA' - T dQ T + dG = 0
        control::double_double_product(dA, Td, Y);
        control::double_double_product(T, {dC2.transpose(), {}}, V);
        control::double_double_product(V, control::transposed(TC2t), P);
        control::add_to_double_double(Y, P, -1.0);
        control::double_double_product(dB2, {B2.transpose(), {}}, P);
        control::add_to_double_double(Y, P, a2);
        control::symmetric_residual(Y, {}, rhs);
        are.T.d.push_back(lyapT_transposed->solve_transposed(rhs));
    }
    return are;
}

namespace {

// First-order distance to where the gap closes; infinite when it does not change with x.
double crossing_distance(double gap, const Vec& dgap) {
    const double slope = dgap.norm();
    return slope > 0.0 ? gap / slope : std::numeric_limits<double>::infinity();
}

bool is_diagonal(const AreSolutions& are) {
    if (!are.S.value.isDiagonal(0.0) || !are.T.value.isDiagonal(0.0)) return false;
    for (const Mat& d : are.S.d)
        if (!d.isDiagonal(0.0)) return false;
    for (const Mat& d : are.T.d)
        if (!d.isDiagonal(0.0)) return false;
    return true;
}

// design_controller for diagonal S, T and tangents (the diagonal AREs (4.71)-(4.72)): the same
// formulas on the diagonals, W = (1 - gamma^2) I + S T and M = W^-T T diagonal, so no n x n
// product or solve; only A_K and its tangents are n x n (rank-m updates of A), and only for the
// `full` form.
Design diagonal_design(const GeneralizedPlant& plant, const DiagonalAreSolutions& are, const Parameters& p,
                       ControllerForm form) {
    const int n = plant.states(), nd = plant.design_size();
    const double a2 = p.alpha * p.alpha;
    const Vec &s = are.s.value, &t = are.t.value;
    const Vec st = s.cwiseProduct(t);
    // lambda_max(S T): its eigenvector is a unit vector; both states of a 2x2 block share s_i t_i,
    // so the competitor is the best other block's value.
    Eigen::Index top = 0, next = -1;
    const double lambda = n > 0 ? st.maxCoeff(&top) : 0.0;
    double second = 0.0;
    for (const ModalBlock& b : plant.blocks)
        if (!(top >= b.offset && top < b.offset + b.size) && st[b.offset] >= second) second = st[b.offset], next = b.offset;
    if (!std::isfinite(lambda) || lambda < 0.0)
        throw NumericalError("gamma_min_invalid", fmt::format("lambda_max(S T) = {} is not a finite non-negative number", lambda));
    Design d;
    d.lambda_gap = lambda > 0.0 ? (lambda - second) / lambda : 0.0;
    d.gamma_min = std::sqrt(1.0 + lambda);
    d.gamma = p.beta * d.gamma_min;
    const double g2 = d.gamma * d.gamma;
    const Vec w = st.array() + (1.0 - g2);  // W (4.77)
    const Vec m = t.cwiseQuotient(w);       // W^-T T
    const Mat& A = plant.A.value;
    const Mat& B2 = plant.B2.value;
    const Mat& C2 = plant.C2.value;
    d.K.CK.value = a2 * B2.transpose() * s.asDiagonal();
    d.K.BK.value = g2 * m.asDiagonal() * C2.transpose();
    const bool full = form == ControllerForm::full;
    if (full) {
        d.K.AK.value = A;
        d.K.AK.value.noalias() -= B2 * d.K.CK.value;
        d.K.AK.value.noalias() += d.K.BK.value * C2;
    }
    d.d_gamma_min.resize(nd);
    Vec dgap(nd);
    Vec dw(n), dm(n);  // per direction, kept: no allocation per design variable
    for (int k = 0; k < nd; ++k) {
        const Vec &ds = are.s.d[k], &dt = are.t.d[k];
        // d lambda = v'T (dS T + S dT) v / (v'T v) with v = e_top.
        const double dlambda = n > 0 && t[top] != 0.0 ? ds[top] * t[top] + s[top] * dt[top] : 0.0;
        dgap[k] = next >= 0 ? dlambda - (ds[next] * t[next] + s[next] * dt[next]) : 0.0;
        const double dgmin = dlambda / (2.0 * d.gamma_min);
        d.d_gamma_min[k] = dgmin;
        const double dg2 = 2.0 * d.gamma * p.beta * dgmin;
        dw = (ds.cwiseProduct(t) + s.cwiseProduct(dt)).array() - dg2;
        dm = (dt - dw.cwiseProduct(m)).cwiseQuotient(w);
        const Mat& dB2 = plant.B2.d[k];
        const Mat& dC2 = plant.C2.d[k];
        // Each in one pass: the same two terms, each rounded and then added as in two statements,
        // as long as the compiler does not contract a product and the sum into an FMA (no -mfma in
        // this portable build; with contraction the one-pass sum could round differently).
        Mat dCK = a2 * (dB2.transpose() * s.asDiagonal()) + a2 * (B2.transpose() * ds.asDiagonal());
        Mat dBK = (dg2 * m + g2 * dm).asDiagonal() * C2.transpose() + g2 * (m.asDiagonal() * dC2.transpose());
        if (full) {
            Mat dAK = plant.A.d[k];
            dAK.noalias() -= dB2 * d.K.CK.value;
            dAK.noalias() -= B2 * dCK;
            dAK.noalias() += dBK * C2;
            dAK.noalias() += d.K.BK.value * dC2;
            d.K.AK.d.push_back(std::move(dAK));
        }
        d.K.CK.d.push_back(std::move(dCK));
        d.K.BK.d.push_back(std::move(dBK));
    }
    if (next >= 0) d.crossing_distance = crossing_distance(lambda - second, dgap);
    return d;
}

}  // namespace

Design design_controller(const GeneralizedPlant& plant, const AreSolutions& are, const Parameters& p, DesignPath path,
                         ControllerForm form) {
    if (path == DesignPath::automatic && is_diagonal(are)) {
        DiagonalAreSolutions diagonals{{are.S.value.diagonal(), {}}, {are.T.value.diagonal(), {}}};
        for (std::size_t k = 0; k < are.S.d.size(); ++k) {
            diagonals.s.d.push_back(are.S.d[k].diagonal());
            diagonals.t.d.push_back(are.T.d[k].diagonal());
        }
        return diagonal_design(plant, diagonals, p, form);
    }
    const bool full = form == ControllerForm::full;
    const Mat& S = are.S.value;
    const Mat& T = are.T.value;
    const int n = plant.states(), nd = plant.design_size();
    const double a2 = p.alpha * p.alpha;
    // lambda_max(S T) with its derivative (Sec. 5.9). S T has real non-negative eigenvalues; with
    // right eigenvector v the left one is T v, so d lambda = v'T (dS T + S dT) v / (v'T v).
    const Mat ST = S * T;
    double lambda = 0.0;
    Vec v;
    const bool diagonal = S.isDiagonal(0.0) && T.isDiagonal(0.0);
    double second = 0.0;  // the next eigenvalue of S T, for the smoothness diagnostic
    Vec v2;               // its right eigenvector (empty: not known)
    if (diagonal) {
        Eigen::Index k = 0;
        lambda = ST.diagonal().maxCoeff(&k);
        v = Vec::Unit(n, k);
        // Both states of a 2x2 block share s_i t_i: the competitor is the best other block's value.
        for (const ModalBlock& b : plant.blocks)
            if (!(k >= b.offset && k < b.offset + b.size) && ST(b.offset, b.offset) >= second)
                second = ST(b.offset, b.offset), v2 = Vec::Unit(n, b.offset);
    } else {
        // With S = L L' (Cholesky), S T is similar to the symmetric L' T L: its eigenvalues come out
        // to full accuracy, and v = L u. A semidefinite S falls back to the general eigensolver.
        const Eigen::LLT<Mat> llt(S);
        if (llt.info() == Eigen::Success) {
            const Mat L = llt.matrixL();
            const Eigen::SelfAdjointEigenSolver<Mat> es(L.transpose() * T * L);
            lambda = es.eigenvalues()[n - 1];
            if (n > 1) second = es.eigenvalues()[n - 2], v2 = L * es.eigenvectors().col(n - 2);
            v = L * es.eigenvectors().col(n - 1);
        } else {
            Eigen::EigenSolver<Mat> es(ST);
            Eigen::Index k = 0;
            lambda = es.eigenvalues().real().maxCoeff(&k);
            v = es.eigenvectors().col(k).real();
            for (Eigen::Index j = 0; j < n; ++j)
                if (j != k) second = std::max(second, es.eigenvalues()[j].real());
        }
    }
    if (!std::isfinite(lambda) || lambda < 0.0)
        throw NumericalError("gamma_min_invalid", fmt::format("lambda_max(S T) = {} is not a finite non-negative number", lambda));
    const Vec Tv = T * v;
    const double vTv = v.dot(Tv);
    const Vec Tv2 = v2.size() ? Vec(T * v2) : Vec();
    const double v2Tv2 = v2.size() ? v2.dot(Tv2) : 0.0;
    Vec dgap(nd);
    Design d;
    d.lambda_gap = lambda > 0.0 ? (lambda - second) / lambda : 0.0;
    d.gamma_min = std::sqrt(1.0 + lambda);
    d.gamma = p.beta * d.gamma_min;
    const double g2 = d.gamma * d.gamma;
    const Mat W = (1.0 - g2) * Mat::Identity(n, n) + ST;  // (4.77)
    const Eigen::PartialPivLU<Mat> Wt(W.transpose());
    const Mat M = Wt.solve(T);                            // W^-T T
    const Mat& A = plant.A.value;
    const Mat& B2 = plant.B2.value;
    const Mat& C2 = plant.C2.value;
    d.K.CK.value = control_gain(B2, S, a2);
    d.K.BK.value = g2 * M * C2.transpose();
    if (full) d.K.AK.value = A - B2 * d.K.CK.value + d.K.BK.value * C2;
    d.d_gamma_min.resize(nd);
    for (int k = 0; k < nd; ++k) {
        const Mat& dS = are.S.d[k];
        const Mat& dT = are.T.d[k];
        const Mat dST = dS * T + S * dT;  // d(S T), shared by both eigenvalue derivatives and dW
        const double dlambda = vTv != 0.0 ? Tv.dot(dST * v) / vTv : 0.0;
        dgap[k] = v2Tv2 != 0.0 ? dlambda - Tv2.dot(dST * v2) / v2Tv2 : 0.0;
        const double dgmin = dlambda / (2.0 * d.gamma_min);
        d.d_gamma_min[k] = dgmin;
        const double dg2 = 2.0 * d.gamma * p.beta * dgmin;
        Mat dW = dST;
        dW.diagonal().array() -= dg2;
        const Mat dM = Wt.solve(dT - dW.transpose() * M);
        const Mat& dB2 = plant.B2.d[k];
        const Mat& dC2 = plant.C2.d[k];
        d.K.CK.d.push_back(a2 * (dB2.transpose() * S + B2.transpose() * dS));
        d.K.BK.d.push_back(dg2 * M * C2.transpose() + g2 * (dM * C2.transpose() + M * dC2.transpose()));
        if (full)
            d.K.AK.d.push_back(plant.A.d[k] - dB2 * d.K.CK.value - B2 * d.K.CK.d[k] + d.K.BK.d[k] * C2 +
                               d.K.BK.value * dC2);
    }
    if (v2Tv2 != 0.0) d.crossing_distance = crossing_distance(lambda - second, dgap);
    return d;
}

void fill_tables(const GeneralizedPlant& plant, double alpha, Evaluation& ev) {
    const Mat& A = plant.A.value;
    auto gram_c = [&](const Mat& B) { return Vec(control::lyapunov(A, B * B.transpose()).diagonal()); };
    auto gram_o = [&](const Mat& C) { return Vec(control::lyapunov(A.transpose(), C.transpose() * C).diagonal()); };
    const std::vector<std::string> states = state_labels(plant);
    ev.tables["table_6_3"] = column_table("Controllability Gramians (Table 6.3), diagonal entries", states,
                                          {{"(A, B1) exact", gram_c(plant.B1.value)},
                                           {"(A, B1) diagonal", diagonal_gramian(plant, plant.B1, true).value},
                                           {"(A, B2) exact", gram_c(plant.B2.value)},
                                           {"(A, B2) diagonal", diagonal_gramian(plant, plant.B2, true).value}});
    ev.tables["table_6_4"] = column_table("Observability Gramians (Table 6.4), diagonal entries", states,
                                          {{"(C1, A) exact", gram_o(plant.C1.value)},
                                           {"(C1, A) diagonal", diagonal_gramian(plant, plant.C1, false).value},
                                           {"(C2, A) exact", gram_o(plant.C2.value)},
                                           {"(C2, A) diagonal", diagonal_gramian(plant, plant.C2, false).value}});
    GeneralizedPlant value_only = plant;  // the tables need no derivatives
    for (DMat* m : {&value_only.A, &value_only.B1, &value_only.B2, &value_only.C1, &value_only.C2}) m->d.clear();
    const AreSolutions exact = exact_ares(value_only, alpha);
    const AreSolutions diag = diagonal_ares(value_only, alpha);
    ev.tables["table_6_5"] = column_table("ARE solutions (Table 6.5), diagonal entries", states,
                                          {{"CARE exact", Vec(exact.S.value.diagonal())},
                                           {"CARE diagonal", Vec(diag.S.value.diagonal())},
                                           {"FARE exact", Vec(exact.T.value.diagonal())},
                                           {"FARE diagonal", Vec(diag.T.value.diagonal())}});
}

std::string instability_hint() {
    return "a smaller alpha or a larger beta (approximate ARE solutions do not guarantee stability)";
}

Evaluation evaluate(const GeneralizedPlant& plant, const Parameters& p, AreSolution kind,
                    const EvaluationRequest& request) {
    if (!plant.block_diagonal)
        throw Error("coprime controller: the generalized plant must be block-diagonalized (Thm 2.6.1) first");
    // The diagonal AREs go to the diagonal design as vectors (what design_controller would find
    // in their dense diagonal matrices).
    AreSolutions exact;
    if (kind == AreSolution::exact) exact = exact_ares(plant, p.alpha);
    Design design = kind == AreSolution::diagonal
                        ? diagonal_design(plant, diagonal_are_solutions(plant, p.alpha), p, ControllerForm::gains)
                        : design_controller(plant, exact, p, DesignPath::automatic, ControllerForm::gains);
    // (4.77) is observer-based: the closed loop is block triangular in (x, x + x_K), half-size Schur
    // forms; A_K = A - B2 C_K + B_K C2 is implied by the gains, so its derivatives are never formed.
    // The exact AREs' factored A - B2 C_K is that closed loop's first block.
    Evaluation ev = evaluate_observer_closed_loop(
        plant, ObserverGains{std::move(design.K.BK), std::move(design.K.CK), std::move(exact.control_closed_loop)},
        request);
    ev.scalars["gamma_min"] = design.gamma_min;
    // Only a crossing within reach of a finite-difference step matters to the user (issue 16: a
    // warning on a mere small gap appeared on almost every evaluation).
    if (design.crossing_distance < kCrossingWarningDistance)
        ev.warnings.push_back(fmt::format(
            "lambda_max(S T) and the next eigenvalue of S T cross about {:.2e} (design-variable units) from x "
            "(relative gap {:.2e}): gamma_min and J have a kink there, so finite differences with larger steps "
            "straddle it and disagree with the gradient, which is that of the branch at x; check the gradient "
            "with check-gradient --step {:.1e} or at a point farther from the crossing",
            design.crossing_distance, design.lambda_gap, design.crossing_distance / 4));
    ev.scalars["gamma"] = design.gamma;
    // gamma is a level of the normalized-coprime-factor loop (Sec. 4.1.1), not of the weighted
    // w -> z loop whose norm closed_loop_hinf is: a norm above gamma is no failure.
    if (request.report)
        ev.notes.push_back(fmt::format("gamma {:.9g} is the coprime-factor gamma (beta gamma_min, Sec. 4.1.1): a "
                                       "robustness level of the normalized coprime factors, not a bound on the "
                                       "closed-loop H-infinity norm closed_loop_hinf",
                                       design.gamma));
    if (request.tables) fill_tables(plant, p.alpha, ev);
    return ev;
}

}  // namespace flexloc::coprime
