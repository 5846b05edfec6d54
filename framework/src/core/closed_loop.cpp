#include "core/exactly_zero.hpp"
#include "core/h2_block_triangular.hpp"
#include "core/h2_eigen.hpp"
#include "flexloc/closed_loop.hpp"
#include "flexloc/control.hpp"
#include "flexloc/errors.hpp"

#include <Eigen/Eigenvalues>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>
#include <utility>
#include <vector>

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

// The SDK contract of ControllerMatrices and ObserverGains (closed_loop.hpp): shapes that fit the
// plant, and derivative lists of exactly the plant's length (zero matrices where K does not depend
// on x). `AK` is null for ObserverGains, whose A_K is implied. A controller that breaks it gets an
// Error naming the rule, not out-of-range reads.
void check_controller_matrices(const GeneralizedPlant& p, const DMat* AK, const DMat& BK, const DMat& CK,
                               const char* function) {
    const long nk = AK ? AK->value.rows() : BK.value.rows(), ny = p.C2.value.rows(), nu = p.B2.value.cols();
    auto shape = [](const Mat& M) { return fmt::format("{} x {}", M.rows(), M.cols()); };
    if ((AK && AK->value.cols() != nk) || BK.value.rows() != nk || BK.value.cols() != ny || CK.value.rows() != nu ||
        CK.value.cols() != nk)
        throw Error(fmt::format("{}: controller matrices {}B_K {}, C_K {} do not fit a plant with {} measurements and "
                                "{} controls (rule controller_matrices.shape: {}B_K nk x {}, C_K {} x nk)",
                                function, AK ? "A_K " + shape(AK->value) + ", " : "", shape(BK.value),
                                shape(CK.value), ny, nu, AK ? "A_K nk x nk, " : "", ny, nu));
    const auto n = static_cast<std::size_t>(p.design_size());
    if ((AK && AK->d.size() != n) || BK.d.size() != n || CK.d.size() != n)
        throw Error(fmt::format("{}: the controller matrices carry {}{}/{} derivatives ({}B_K/C_K), the generalized "
                                "plant {} (rule controller_matrices.derivatives: one per design variable whenever the "
                                "plant has them, zero matrices where K does not depend on x)",
                                function, AK ? fmt::format("{}/", AK->d.size()) : "", BK.d.size(), CK.d.size(),
                                AK ? "A_K/" : "", n));
    for (std::size_t k = 0; k < n; ++k)
        if ((AK && (AK->d[k].rows() != nk || AK->d[k].cols() != nk)) || BK.d[k].rows() != nk ||
            BK.d[k].cols() != ny || CK.d[k].rows() != nu || CK.d[k].cols() != nk)
            throw Error(fmt::format("{}: derivative {} of the controller matrices is {}{}/{}, not the values' shapes "
                                    "(rule controller_matrices.derivative_shape)",
                                    function, k, AK ? shape(AK->d[k]) + "/" : "", shape(BK.d[k]), shape(CK.d[k])));
}

// The value of K as a StateSpace (D_K = 0: y enters the controller through its states only).
StateSpace controller_realization(const GeneralizedPlant& p, const Mat& AK, const Mat& BK, const Mat& CK) {
    return {AK, BK, CK, Mat::Zero(p.B2.value.cols(), p.C2.value.rows())};
}

}  // namespace

DClosedLoop close_loop(const GeneralizedPlant& p, const ControllerMatrices& K) {
    const Pieces v{p.A.value, p.B1.value, p.B2.value, p.C1.value, p.C2.value, p.D11.value,
                   p.D12.value, p.D21.value, K.AK.value, K.BK.value, K.CK.value};
    check_controller_matrices(p, &K.AK, K.BK, K.CK, "close_loop");
    DClosedLoop cl;
    assemble(v, nullptr, cl.A.value, cl.B.value, cl.C.value);
    cl.D.value = p.D11.value;
    cl.controller = controller_realization(p, K.AK.value, K.BK.value, K.CK.value);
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

// The Evaluation of a stable closed loop from J, its gradient and the spectral abscissa (shared
// by both evaluation paths).
Evaluation finished_evaluation(ClosedLoop loop, std::optional<StateSpace> controller, double J, Vec gradient,
                               double abscissa, const EvaluationRequest& request) {
    Evaluation ev;
    ev.stability_margin = abscissa;
    ev.closed_loop_stable = true;
    ev.J = J;
    if (request.gradient) ev.gradient = std::move(gradient);
    if (!std::isfinite(ev.J) || (request.gradient && !ev.gradient.allFinite()))
        throw NumericalError("objective_not_finite", "closed-loop H2^2 or its gradient is not finite");
    if (request.report) ev.scalars["closed_loop_hinf"] = control::hinf_norm(loop.A, loop.B, loop.C, loop.D);
    ev.closed_loop = std::move(loop);
    ev.controller = std::move(controller);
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
        // How damped the rightmost eigenvalue is relative to its own size: ~0 for an undamped mode
        // the actuators do not reach, O(1) for a well-damped one that only the roundoff margin
        // (which scales with ||A_c||) could not tell from the axis.
        const Eigen::VectorXcd eigenvalues = Eigen::EigenSolver<Mat>(loop.A.value, false).eigenvalues();
        Eigen::Index rightmost = 0;
        if (eigenvalues.size() > 0) eigenvalues.real().maxCoeff(&rightmost);
        const double relative_damping =
            eigenvalues.size() > 0 ? std::abs(eigenvalues(rightmost).real()) / std::max(std::abs(eigenvalues(rightmost)), 1e-300) : 0.0;
        if (abscissa < 0.0 && relative_damping > 1e-9)
            throw NumericalError("closed_loop_unstable",
                                 fmt::format("closed-loop stability cannot be established: max Re(lambda(A_c)) = {:.6g} "
                                             "is negative but within the roundoff margin of a closed loop whose largest "
                                             "entry is {:.3g} ({}); the model's time scales span too many orders of "
                                             "magnitude: check extreme material, geometry or weight values",
                                             abscissa, size, e.what()));
        const std::string why =
            abscissa < 0.0 || std::abs(abscissa) <= 1e-9 * size
                ? "marginally stable: a mode is neither damped nor reached by any actuator (e.g. every pair on "
                  "a node of an undamped mode), so the H2 norm is infinite; move the pairs or add damping"
                : "the controller does not stabilize the plant at this design point: try another start point";
        throw NumericalError("closed_loop_unstable",
                             fmt::format("closed loop is unstable: max Re(lambda(A_c)) = {:.6g} {}; {}", abscissa,
                                         abscissa < 0.0 ? "is within roundoff of 0" : ">= 0", why));
    }
    return finished_evaluation(ClosedLoop{loop.A.value, loop.B.value, loop.C.value, loop.D.value}, loop.controller, h2.J,
                               std::move(h2.gradient), h2.spectral_abscissa, request);
}

namespace {

// <S, dX>, an exact 0 when either is empty: dX a zero derivative, or S a sensitivity not formed
// because its whole derivative list is zero. Skipping is not multiplying by 0: a NaN or Inf in a
// skipped S does not turn this term into NaN (the other terms, from the same Gramians, still
// carry it).
double inner(const Mat& S, const Mat& dX) {
    return S.size() == 0 || dX.size() == 0 ? 0.0 : S.cwiseProduct(dX).sum();
}
// The empty matrix that stands for a zero block or derivative (an unformed sensitivity, a missing
// tangent, an empty input block of sensitivity_rows_product).
const Mat& empty_matrix() {
    static const Mat none;
    return none;
}
const Mat& tangent(const DMat& M, std::size_t k) { return k < M.d.size() ? M.d[k] : empty_matrix(); }

bool all_zero(const std::vector<Mat>& derivatives) {
    for (const Mat& d : derivatives)
        if (d.size() && !detail::exactly_zero(d)) return false;
    return true;
}

// Whether the controller's dA_K[k] is dA - dB2 C_K - B2 dC_K + dB_K C2 + B_K dC2 to within the
// rounding of forming that sum ((m + 5) eps times the Frobenius norms of its terms, which bound
// the entrywise |products|); `residual` = dA_K - (that sum) either way.
bool dAK_is_derivative_of_observer_form(const GeneralizedPlant& plant, const DMat& AK, const DMat& BK, const DMat& CK,
                                        std::size_t k, Mat& residual) {
    const Mat &dA = tangent(plant.A, k), &dB2 = tangent(plant.B2, k), &dC2 = tangent(plant.C2, k);
    const Mat &dCK = tangent(CK, k), &dBK = tangent(BK, k);
    residual = tangent(AK, k);
    double size = residual.norm();
    if (dA.size()) {
        residual -= dA;
        size += dA.norm();
    }
    if (dB2.size()) {
        residual.noalias() += dB2 * CK.value;
        size += dB2.norm() * CK.value.norm();
    }
    if (dCK.size()) {
        residual.noalias() += plant.B2.value * dCK;
        size += plant.B2.value.norm() * dCK.norm();
    }
    if (dBK.size()) {
        residual.noalias() -= dBK * plant.C2.value;
        size += dBK.norm() * plant.C2.value.norm();
    }
    if (dC2.size()) {
        residual.noalias() -= BK.value * dC2;
        size += BK.value.norm() * dC2.norm();
    }
    const double m = static_cast<double>(std::max(plant.B2.value.cols(), plant.C2.value.rows()));
    return residual.norm() <= (m + 5.0) * std::numeric_limits<double>::epsilon() * size;
}

// The thin products of P = J_A~ that observer_gradient contracts (see there): blocks of
//   P [-C_K' 0; C_K' C2'] and P' [B2 0; 0 B_K] (dA_K through its pieces), or of
//   P [-C_K' C2'; C_K' 0] and P' [B2 0; B2 B_K] (dense G22):
// B2 = top left (plus bottom left with dense G22) of the first and CK = bottom left - top left of
// the second (n x nu); BK = bottom right of the first and C2 = bottom right (top right with dense
// G22) of the second (n x ny).
struct ThinSensitivities {
    Mat B2, CK, BK, C2;
};
template <class H2Solver>
ThinSensitivities thin_sensitivities(H2Solver& h2, const Mat& B2, const Mat& C2, const Mat& BK, const Mat& CK,
                                     bool dense_G22) {
    const long n = B2.rows(), nu = B2.cols(), ny = C2.rows();
    ThinSensitivities P;
    if constexpr (std::is_same_v<H2Solver, control::detail::BlockTriangularH2>) {
        // Block by block: half the columns of [-C_K' 0; C_K' C2'] and [B2 0; 0 B_K] are zero
        // blocks, and a quarter of the rows of the products unused (beam_modal 10 modes,
        // 16 pairs: ~40 % of sensitivity_products' multiplications).
        const Mat& none = empty_matrix();
        // Y X when the products' columns outnumber the loop's states (sensitivity_products' rule).
        const bool YX = 2 * (nu + ny) > 2 * n;
        const Mat CKt = CK.transpose();
        const Mat minus_CKt = -CKt;
        const Mat C2t = C2.transpose();
        if (dense_G22) {
            Mat both;
            h2.sensitivity_rows_product(-1, false, minus_CKt, CKt, both, YX);
            P.B2 = both.topRows(n) + both.bottomRows(n);
            h2.sensitivity_rows_product(1, false, C2t, none, P.BK, YX);
            h2.sensitivity_rows_product(-1, true, B2, B2, both, YX);
            P.CK = both.bottomRows(n) - both.topRows(n);
            h2.sensitivity_rows_product(0, true, none, BK, P.C2, YX);
        } else {
            h2.sensitivity_rows_product(0, false, minus_CKt, CKt, P.B2, YX);
            h2.sensitivity_rows_product(1, false, none, C2t, P.BK, YX);
            Mat both;
            h2.sensitivity_rows_product(-1, true, B2, none, both, YX);
            P.CK = both.bottomRows(n) - both.topRows(n);
            h2.sensitivity_rows_product(1, true, none, BK, P.C2, YX);
        }
    } else {
        Mat right = Mat::Zero(2 * n, nu + ny), left = Mat::Zero(2 * n, nu + ny);
        right.topLeftCorner(n, nu) = -CK.transpose();
        right.bottomLeftCorner(n, nu) = CK.transpose();
        left.topLeftCorner(n, nu) = B2;
        left.bottomRightCorner(n, ny) = BK;
        if (dense_G22) {
            right.topRightCorner(n, ny) = C2.transpose();
            left.bottomLeftCorner(n, nu) = B2;
        } else {
            right.bottomRightCorner(n, ny) = C2.transpose();
        }
        Mat P_right, Pt_left;
        h2.sensitivity_products(right, left, P_right, Pt_left);
        P.B2 = P_right.topLeftCorner(n, nu);
        if (dense_G22) P.B2 += P_right.bottomLeftCorner(n, nu);
        P.CK = Pt_left.bottomLeftCorner(n, nu) - Pt_left.topLeftCorner(n, nu);
        P.BK = P_right.bottomRightCorner(n, ny);
        P.C2 = dense_G22 ? Pt_left.topRightCorner(n, ny) : Pt_left.bottomRightCorner(n, ny);
    }
    return P;
}

// The gradient of the observer loop's J from the sensitivities of its block-triangular form
// A~ = T A_c T^-1 (T = [I 0; I I], (x, x_K) -> (x, x + x_K)), B~ = T B_c, C~ = C_c T^-1:
// J_Ac = T' J_A~ T^-T, J_Bc = T' J_B~, J_Cc = J_C~ T^-T, i.e. with P = J_A~, H = J_B~, F = J_C~:
//   J_Ac = [P11 + P21, P12 + P22 - P11 - P21; P21, P22 - P21], J_Bc = [H1 + H2; H2],
//   J_Cc = [F1, F2 - F1],
// contracted with dA_c = [dA, dB2 C_K + B2 dC_K; dB_K C2 + B_K dC2, dA_K], dB_c = [dB1; dB_K D21 +
// B_K dD21], dC_c = [dC1, dD12 C_K + D12 dC_K]. A_K = A - B2 C_K + B_K C2 is checked by the caller
// (or implied, ObserverGains), so dA_K is contracted as dA - dB2 C_K - B2 dC_K + dB_K C2 + B_K dC2
// through its pieces (plus <G22, the rest> when the controller's dA_K differs from it beyond
// rounding), and the blocks of J_Ac sum to
//   <P11 + P22, dA> + <(P12 - P11) C_K', dB2> + <B2' (P12 - P11), dC_K> + <P22 C2', dB_K> + <B_K' P22, dC2>:
// thin products of P only (P [-C_K' 0; C_K' C2'] and P' [B2 0; 0 B_K]), O(n^2 m); the dense blocks
// P11 + P22 only when some plant dA is nonzero (structures whose A depends on x), and P22 - P21
// only for a controller whose dA_K is not that derivative (h2_optimal's envelope gradient).
// `K_AK` is the controller's A_K with its derivatives, or null for ObserverGains: then dA_K is that
// derivative by definition, and neither checked nor formed. `H2Solver`: BlockTriangularH2 or
// EigenObserverH2 (the same sensitivity products).
template <class H2Solver>
Vec observer_gradient(const GeneralizedPlant& plant, const DMat* K_AK, const DMat& K_BK, const DMat& K_CK, H2Solver& h2) {
    const long n = plant.states(), nu = plant.B2.value.cols(), ny = plant.C2.value.rows();
    const Mat &B2 = plant.B2.value, &C2 = plant.C2.value, &D12 = plant.D12.value, &D21 = plant.D21.value;
    const Mat &BK = K_BK.value, &CK = K_CK.value;
    const std::size_t nd = K_BK.d.size();
    // Checking dA_K against its pieces costs 2 n^2 (nu + ny) per design variable, the dense blocks
    // P21 and P22 ~8 n^3 once: with many variables and pairs on a small plant (beam_modal 10 modes,
    // 16 pairs) G22 = P22 - P21 is contracted with the controller's own dA_K instead, and the
    // other blocks as before: G11 = P11 + P21 for dA, G12 = P12 + P22 - P11 - P21 and G21 = P21
    // through thin products. Gains alone need no check, so always the pieces.
    const bool dense_G22 = K_AK && 4 * n < (nu + ny) * static_cast<long>(nd);
    const ThinSensitivities P = thin_sensitivities(h2, B2, C2, BK, CK, dense_G22);
    // Derivative lists that are zero throughout (pairs moving on a structure with fixed
    // disturbance points leave B1, C1, D12, D21 alone: beam_modal) contribute nothing: their
    // sensitivities are neither formed nor contracted (one scan each, what one contraction reads),
    // and without dB1 only J_B's bottom rows (E2) are formed.
    const bool B1_moves = !all_zero(plant.B1.d), C1_moves = !all_zero(plant.C1.d);
    const bool D12_moves = !all_zero(plant.D12.d), D21_moves = !all_zero(plant.D21.d);
    Mat J_B, J_C;
    h2.input_output_sensitivities(J_B, J_C, B1_moves);
    const Mat E2 = J_B.bottomRows(n);
    const Mat E1 = B1_moves ? Mat(J_B.topRows(n) + E2) : Mat();
    const Mat K1 = J_C.leftCols(n);
    const Mat K2 = J_C.rightCols(n) - K1;
    // dB2: (P12 - P11) C_K' (pieces) or G12 C_K'; dC_K: B2' (P12 - P11) or B2' G12; dB_K: P22 C2'
    // or G21 C2'; dC2: B_K' P22 or B_K' G21.
    const Mat& S_B2 = P.B2;
    const Mat S_CK = P.CK.transpose() + D12.transpose() * K2;
    const Mat S_BK = P.BK + E2 * D21.transpose();
    const Mat S_C2 = P.C2.transpose();
    const Mat S_D21 = D21_moves ? Mat(BK.transpose() * E2) : Mat();
    const Mat S_D12 = D12_moves ? Mat(K2 * CK.transpose()) : Mat();
    const Mat& S_C1 = C1_moves ? K1 : empty_matrix();
    Mat S_A, block, G22;
    auto form_G22 = [&] {
        if (G22.size()) return;
        h2.sensitivity_block(1, 1, G22);
        h2.sensitivity_block(1, 0, block);
        G22 -= block;
    };
    if (!all_zero(plant.A.d)) {
        // P11 + P22 (pieces) or G11 = P11 + P21.
        h2.sensitivity_block(0, 0, S_A);
        h2.sensitivity_block(1, dense_G22 ? 0 : 1, block);
        S_A += block;
    }
    if (dense_G22) form_G22();
    Vec gradient(static_cast<Eigen::Index>(nd));
    Mat residual;
    for (std::size_t k = 0; k < nd; ++k) {
        // An empty sensitivity stands for a zero derivative list: its term is an exact 0, skipped,
        // not a product with 0, so a non-finite sensitivity there leaves it 0 (inner).
        double g = inner(S_A, tangent(plant.A, k)) + inner(S_B2, tangent(plant.B2, k)) +
                   inner(S_CK, tangent(K_CK, k)) + inner(S_BK, tangent(K_BK, k)) + inner(S_C2, tangent(plant.C2, k)) +
                   inner(E1, tangent(plant.B1, k)) + inner(S_D21, tangent(plant.D21, k)) +
                   inner(S_C1, tangent(plant.C1, k)) + inner(S_D12, tangent(plant.D12, k));
        if (dense_G22) {
            g += inner(G22, tangent(*K_AK, k));
        } else if (K_AK && !dAK_is_derivative_of_observer_form(plant, *K_AK, K_BK, K_CK, k, residual)) {
            // A controller's dA_K need not be the derivative of A - B2 C_K + B_K C2 (one held
            // fixed while the plant moves has dA_K = 0): the rest goes through the dense G22.
            form_G22();
            g += inner(G22, residual);
        }
        gradient[static_cast<Eigen::Index>(k)] = g;
    }
    return gradient;
}

// The block starts of a block-diagonalized plant's A (plus a final n), or false when A is not
// exactly blockdiag(plant.blocks): the eigen path needs A's modal blocks.
bool modal_block_starts(const GeneralizedPlant& plant, std::vector<Eigen::Index>& starts) {
    const Mat& A = plant.A.value;
    const Eigen::Index n = A.rows();
    starts.clear();
    if (!plant.block_diagonal) return false;
    Eigen::Index next = 0;
    for (const ModalBlock& block : plant.blocks) {
        if (block.offset != next || (block.size != 1 && block.size != 2)) return false;
        starts.push_back(next);
        next += block.size;
    }
    if (next != n) return false;
    starts.push_back(n);
    // Zero outside the blocks, column by column (O(n^2), beside the O(n^2 m^2) it enables).
    for (std::size_t b = 0; b + 1 < starts.size(); ++b) {
        const Eigen::Index s = starts[b], size = starts[b + 1] - s;
        for (Eigen::Index j = s; j < s + size; ++j)
            if ((s > 0 && (A.col(j).head(s).array() != 0.0).any()) ||
                (A.col(j).tail(n - s - size).array() != 0.0).any())
                return false;
    }
    return true;
}

}  // namespace

namespace {

// The controller whose A_K is the observer form of the gains B_K, C_K, with dA_K formed from its
// pieces: what evaluate_observer_closed_loop(ObserverGains) stands for, for the general path when
// the block-triangular solve finds the loop unstable.
ControllerMatrices observer_controller(const GeneralizedPlant& plant, const DMat& BK, const DMat& CK, const Mat& AK) {
    ControllerMatrices K{{AK, {}}, BK, CK};
    for (std::size_t k = 0; k < BK.d.size(); ++k) {
        Mat dAK = plant.A.d[k];
        dAK.noalias() -= plant.B2.d[k] * CK.value;
        dAK.noalias() -= plant.B2.value * CK.d[k];
        dAK.noalias() += BK.d[k] * plant.C2.value;
        dAK.noalias() += BK.value * plant.C2.d[k];
        K.AK.d.push_back(std::move(dAK));
    }
    return K;
}

// Both evaluate_observer_closed_loop: `K_AK` is the controller's A_K (checked against the observer
// form), or null for ObserverGains (A_K formed here).
Evaluation observer_closed_loop(const GeneralizedPlant& plant, const DMat* K_AK, const DMat& K_BK, const DMat& K_CK,
                                const control::LyapunovSolver* A11_factor, const EvaluationRequest& request) {
    check_controller_matrices(plant, K_AK, K_BK, K_CK, "evaluate_observer_closed_loop");
    const long n = plant.states();
    if (K_BK.value.rows() != n)
        throw Error("evaluate_observer_closed_loop: the controller must have the plant's state dimension");
    const Mat& A = plant.A.value;
    const Mat &B1 = plant.B1.value, &B2 = plant.B2.value, &C1 = plant.C1.value, &C2 = plant.C2.value;
    const Mat &D12 = plant.D12.value, &D21 = plant.D21.value;
    const Mat &BK = K_BK.value, &CK = K_CK.value;
    const Mat B2_CK = B2 * CK, BK_C2 = BK * C2;
    const Mat A11 = A - B2_CK;
    Mat formed_AK;
    if (!K_AK)
        formed_AK = A11 + BK_C2;
    else if ((K_AK->value - (A11 + BK_C2)).norm() > 1e-10 * std::max(1.0, K_AK->value.norm()))
        throw Error("evaluate_observer_closed_loop: A_K is not A - B2 C_K + B_K C2");
    const Mat& AK = K_AK ? K_AK->value : formed_AK;
    if (plant.D11.value.size() > 0 && plant.D11.value.cwiseAbs().maxCoeff() > 0.0)
        throw NumericalError("h2_feedthrough",
                             "closed loop has a direct feedthrough D_c = D11 != 0, so its H2 norm is infinite");
    // The closed loop (4.75) and, with T = [I 0; I I] ((x, x_K) -> (x, x + x_K)), its block
    // triangular form A~ = T A_c T^-1 = [A11, B2 C_K; 0, A22], B~ = T B_c, C~ = C_c T^-1.
    ClosedLoop loop;
    loop.A.resize(2 * n, 2 * n);
    loop.A << A, B2_CK, BK_C2, AK;
    loop.B.resize(2 * n, B1.cols());
    loop.B << B1, BK * D21;
    loop.C.resize(C1.rows(), 2 * n);
    loop.C << C1, D12 * CK;
    loop.D = plant.D11.value;
    Mat Bt = loop.B, Ct = loop.C;
    Bt.bottomRows(n) += loop.B.topRows(n);
    Ct.leftCols(n) -= loop.C.rightCols(n);
    // Block-diagonal plant of at least observer_eigen_path_from() states: the eigen coordinates of
    // A - B2 C_K and A + B_K C2 (rank-m updates of A), verified on every call; otherwise, or when
    // that verification fails, the Schur coordinates.
    thread_local control::detail::EigenObserverH2 eigen_h2;
    thread_local std::vector<Eigen::Index> starts;
    using control::detail::RankUpdateEigen;
    if (n >= control::detail::observer_eigen_path_from() && B2.cols() <= RankUpdateEigen::max_rank &&
        C2.rows() <= RankUpdateEigen::max_rank && modal_block_starts(plant, starts) &&
        eigen_h2.solve(A, starts, B2, CK, BK, C2, Bt, Ct)) {
        Vec gradient;
        if (request.gradient) gradient = observer_gradient(plant, K_AK, K_BK, K_CK, eigen_h2);
        return finished_evaluation(std::move(loop), controller_realization(plant, AK, BK, CK), eigen_h2.J(), std::move(gradient),
                                   eigen_h2.spectral_abscissa(), request);
    }
    // One solver per thread: its work arrays are kept between evaluations.
    thread_local control::detail::BlockTriangularH2 h2;
    const Mat A22 = A + BK_C2;
    double J = 0.0;
    try {
        J = h2.solve_low_rank(A11, B2, CK, A22, Bt, Ct, A11_factor);  // A~12 = B2 C_K, rank m
    } catch (const NumericalError& e) {
        if (e.condition() != "closed_loop_unstable") throw;
        // The general path words the instability.
        return evaluate_closed_loop(
            close_loop(plant, K_AK ? ControllerMatrices{*K_AK, K_BK, K_CK} : observer_controller(plant, K_BK, K_CK, AK)),
            request);
    }
    Vec gradient;
    if (request.gradient) gradient = observer_gradient(plant, K_AK, K_BK, K_CK, h2);
    return finished_evaluation(std::move(loop), controller_realization(plant, AK, BK, CK), J, std::move(gradient),
                               h2.spectral_abscissa(), request);
}

}  // namespace

Evaluation evaluate_observer_closed_loop(const GeneralizedPlant& plant, const ControllerMatrices& K,
                                         const EvaluationRequest& request) {
    return observer_closed_loop(plant, &K.AK, K.BK, K.CK, nullptr, request);
}

Evaluation evaluate_observer_closed_loop(const GeneralizedPlant& plant, const ObserverGains& K,
                                         const EvaluationRequest& request) {
    return observer_closed_loop(plant, nullptr, K.BK, K.CK, K.A11_factor.get(), request);
}

}  // namespace flexloc
