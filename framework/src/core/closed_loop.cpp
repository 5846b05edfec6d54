#include "flexloc/closed_loop.hpp"
#include "flexloc/control.hpp"
#include "flexloc/errors.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace flexloc {

namespace {

struct Pieces {
    const Mat &A, &B1, &B2, &C1, &C2, &D11, &D12, &D21, &AK, &BK, &CK;
};

// Assembles A_c, B_c, C_c for the value (tangent = false) or one derivative direction given the
// value pieces `v` and the tangent pieces `t` (product rule on B2 C_K, B_K C2, B_K D21, D12 C_K).
void assemble(const Pieces& v, const Pieces* t, Mat& Ac, Mat& Bc, Mat& Cc) {
    const long n = v.A.rows(), nk = v.AK.rows();
    Ac.resize(n + nk, n + nk);
    Bc.resize(n + nk, v.B1.cols());
    Cc.resize(v.C1.rows(), n + nk);
    if (!t) {
        Ac << v.A, v.B2 * v.CK, v.BK * v.C2, v.AK;
        Bc << v.B1, v.BK * v.D21;
        Cc << v.C1, v.D12 * v.CK;
    } else {
        Ac << t->A, t->B2 * v.CK + v.B2 * t->CK, t->BK * v.C2 + v.BK * t->C2, t->AK;
        Bc << t->B1, t->BK * v.D21 + v.BK * t->D21;
        Cc << t->C1, t->D12 * v.CK + v.D12 * t->CK;
    }
}

}  // namespace

DClosedLoop close_loop(const GeneralizedPlant& p, const ControllerMatrices& K) {
    const Pieces v{p.A.value, p.B1.value, p.B2.value, p.C1.value, p.C2.value, p.D11.value,
                   p.D12.value, p.D21.value, K.AK.value, K.BK.value, K.CK.value};
    DClosedLoop cl;
    assemble(v, nullptr, cl.A.value, cl.B.value, cl.C.value);
    cl.D.value = p.D11.value;
    const int nd = static_cast<int>(K.AK.d.size());
    cl.A.d.resize(nd);
    cl.B.d.resize(nd);
    cl.C.d.resize(nd);
    cl.D.d.resize(nd);
    for (int k = 0; k < nd; ++k) {
        const Pieces t{p.A.d[k], p.B1.d[k], p.B2.d[k], p.C1.d[k], p.C2.d[k], p.D11.d[k],
                       p.D12.d[k], p.D21.d[k], K.AK.d[k], K.BK.d[k], K.CK.d[k]};
        assemble(v, &t, cl.A.d[k], cl.B.d[k], cl.C.d[k]);
        cl.D.d[k] = p.D11.d[k];
    }
    return cl;
}

namespace {

// The Evaluation of a stable closed loop from its H2 result (shared by both evaluation paths).
Evaluation finished_evaluation(const DClosedLoop& loop, const control::H2Result& h2, const EvaluationRequest& request) {
    Evaluation ev;
    ev.stability_margin = h2.spectral_abscissa;
    ev.closed_loop_stable = true;
    ev.J = h2.J;
    if (request.gradient) ev.gradient = h2.gradient;
    if (!std::isfinite(ev.J) || (request.gradient && !ev.gradient.allFinite()))
        throw NumericalError("objective_not_finite", "closed-loop H2^2 or its gradient is not finite");
    ev.closed_loop = ClosedLoop{loop.A.value, loop.B.value, loop.C.value, loop.D.value};
    if (request.report)
        ev.scalars["closed_loop_hinf"] = control::hinf_norm(loop.A.value, loop.B.value, loop.C.value, loop.D.value);
    return ev;
}

}  // namespace

Evaluation evaluate_closed_loop(const DClosedLoop& loop, const EvaluationRequest& request) {
    if (!loop.A.value.allFinite())
        throw NumericalError("closed_loop_not_finite", "closed loop: the state matrix has non-finite entries");
    if (loop.D.value.size() > 0 && loop.D.value.cwiseAbs().maxCoeff() > 0.0)
        throw NumericalError("h2_feedthrough",
                             "closed loop has a direct feedthrough D_c = D11 != 0, so its H2 norm is infinite");
    static const std::vector<Mat> none;
    control::H2Result h2;
    try {
        // h2_squared checks stability on the Schur form it factors anyway.
        h2 = control::h2_squared(loop.A.value, loop.B.value, loop.C.value, request.gradient ? loop.A.d : none,
                                 request.gradient ? loop.B.d : none, request.gradient ? loop.C.d : none);
    } catch (const NumericalError& e) {
        if (e.condition() != "closed_loop_unstable") throw;
        const double abscissa = control::spectral_abscissa(loop.A.value);
        const double size = std::max(1.0, loop.A.value.cwiseAbs().maxCoeff());
        const std::string why =
            std::abs(abscissa) <= 1e-9 * size
                ? "marginally stable: a mode is neither damped nor reached by any actuator (e.g. every pair on "
                  "a node of an undamped mode), so the H2 norm is infinite; move the pairs or add damping"
                : "the controller does not stabilize the plant at this design point (approximate ARE solutions "
                  "do not guarantee stability): try another start point, a smaller alpha or a larger beta";
        throw NumericalError("closed_loop_unstable",
                             fmt::format("closed loop is unstable: max Re(lambda(A_c)) = {:.6g} >= 0; {}", abscissa, why));
    }
    return finished_evaluation(loop, h2, request);
}

namespace {

// T M T^-1 with T = [I 0; I I] (x, x_K) -> (x, x + x_K), T^-1 = [I 0; -I I], for an (n+n)x(n+n) M.
Mat observer_similarity(const Mat& M, long n) {
    Mat X = M;
    X.bottomRows(n) += M.topRows(n);  // T M
    Mat Y = X;
    Y.leftCols(n) -= X.rightCols(n);  // (T M) T^-1
    return Y;
}
Mat observer_input(const Mat& B, long n) {  // T B
    Mat X = B;
    X.bottomRows(n) += B.topRows(n);
    return X;
}
Mat observer_output(const Mat& C, long n) {  // C T^-1
    Mat X = C;
    X.leftCols(n) -= C.rightCols(n);
    return X;
}

}  // namespace

Evaluation evaluate_observer_closed_loop(const GeneralizedPlant& plant, const ControllerMatrices& K,
                                         const EvaluationRequest& request) {
    const long n = plant.states();
    if (K.AK.value.rows() != n)
        throw Error("evaluate_observer_closed_loop: the controller must have the plant's state dimension");
    const Mat observer = plant.A.value - plant.B2.value * K.CK.value + K.BK.value * plant.C2.value;
    if ((K.AK.value - observer).norm() > 1e-10 * std::max(1.0, observer.norm()))
        throw Error("evaluate_observer_closed_loop: A_K is not A - B2 C_K + B_K C2");
    const DClosedLoop loop = close_loop(plant, K);
    if (loop.D.value.size() > 0 && loop.D.value.cwiseAbs().maxCoeff() > 0.0)
        throw NumericalError("h2_feedthrough",
                             "closed loop has a direct feedthrough D_c = D11 != 0, so its H2 norm is infinite");
    const Mat At = observer_similarity(loop.A.value, n);
    const Mat Bt = observer_input(loop.B.value, n);
    const Mat Ct = observer_output(loop.C.value, n);
    std::vector<Mat> dA, dB, dC;
    if (request.gradient)
        for (size_t k = 0; k < loop.A.d.size(); ++k) {
            dA.push_back(observer_similarity(loop.A.d[k], n));
            dB.push_back(observer_input(loop.B.d[k], n));
            dC.push_back(observer_output(loop.C.d[k], n));
        }
    control::H2Result h2;
    try {
        h2 = control::h2_squared_block_triangular(At.topLeftCorner(n, n), At.topRightCorner(n, n), At.bottomRightCorner(n, n),
                                                  Bt, Ct, dA, dB, dC);
    } catch (const NumericalError& e) {
        if (e.condition() != "closed_loop_unstable") throw;
        return evaluate_closed_loop(loop, request);  // the general path words the instability
    }
    return finished_evaluation(loop, h2, request);
}

}  // namespace flexloc
