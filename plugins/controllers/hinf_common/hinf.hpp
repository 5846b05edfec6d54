// Shared by low_authority_hinf and hinf_exact: the central H-infinity controller (4.25) of
// Sec. 4.1.2 on the scaled generalized plant (4.78)-(4.82), mapped back by (4.85), with the
// Riccati solutions X, Y either diagonal (4.83)-(4.84) or exact (SLICOT SB02OD), gamma_min by
// bisection over every condition of Sec. 4.1.2, and all derivatives with respect to x.
// Not a plugin itself.
#pragma once

#include "flexloc/closed_loop.hpp"
#include "flexloc/controller.hpp"
#include "flexloc/options.hpp"

#include <functional>
#include <string>
#include <vector>

namespace flexloc::hinf {

enum class Method { diagonal, exact };

struct Parameters {
    double gamma_factor = 1.01;     ///< gamma = gamma_factor * gamma_min
    double gamma_tolerance = 1e-4;  ///< relative width of the bisection bracket
    double gamma_max = 1e8;         ///< largest gamma tried before "gamma_infeasible"
    int max_verdicts = 200;         ///< Riccati solves per gamma_min, all loops together, before "gamma_min_work_limit"
};
/// The options of low_authority_hinf and hinf_exact.
Options<Parameters> options();

/// Scaled plant (4.82) with T_w = T_z = I: u~ = S_u u, y~ = S_y y with S_u = (D12'D12)^(1/2),
/// S_y = (D21 D21')^(-1/2), so D12~'D12~ = I and D21~ D21~' = I. A rotation T_w, T_z changes
/// neither the AREs nor the controller once D12'C1 = 0 and B1 D21' = 0, so none is applied.
struct ScaledPlant {
    DMat A, B1, B2, C1, C2;  ///< B2 = B2 S_u^-1, C2 = S_y C2 (4.82); A, B1, C1 unchanged
    Mat R1, R2;              ///< D12'D12 and D21 D21' (constant: the weights do not depend on x)
    Mat Su_inv, Sy;
    Mat B2_unscaled, C2_unscaled;
    /// Diagonal Gramians (4.61)-(4.62) of (A, B1), (A, B2~), (C1, A), (C2~, A) in state order:
    /// only filled for a block-diagonal plant (the low-authority design needs them).
    DVec lc1, lc2, lo1, lo2;
};
/// Checks Sec. 4.1.2 assumptions 2, 3' and 5: NumericalError "D12_rank_deficient",
/// "D21_rank_deficient", "hinf_cross_terms" (D12'C1 != 0 or B1 D21' != 0), "hinf_feedthrough".
ScaledPlant scale(const GeneralizedPlant& plant);

/// X, Y of (4.23)-(4.24) at one gamma for the scaled plant, with partial derivatives.
struct Riccati {
    double gamma = 0.0;
    Mat X, Y;
    std::vector<Mat> dX, dY;   ///< d/dx_k at fixed gamma
    Mat dX_dgamma, dY_dgamma;  ///< d/dgamma at fixed x
    double rho = 0.0;          ///< rho(X Y)
};

/// Solves X, Y at gamma and checks every condition of Sec. 4.1.2 (stabilizing solutions,
/// X, Y >= 0, rho(XY) < gamma^2). Returns "" when all hold, else which condition failed
/// (a sentence); `failed_kind` names it: "x_are", "y_are", "x_psd", "y_psd", "coupling",
/// and for the diagonal method the state index in `failed_state`.
struct Check {
    std::string message;
    std::string kind;
    int state = -1;
    bool ok() const { return message.empty(); }
};
/// `Accuracy::refined` (exact method) polishes X and Y (from the Hamiltonian solvers, SB02OD
/// last; hinf_are.cpp) by Newton steps in extended precision (control::refine_care): needed
/// wherever X, Y feed J, its gradient or a smooth root-finder; `verdict` skips it (pass/fail in
/// the gamma bisection).
enum class Accuracy { verdict, refined };
Check solve(const GeneralizedPlant& plant, const ScaledPlant& s, Method method, double gamma, Riccati& out,
            Accuracy accuracy = Accuracy::refined);
/// Fills the derivatives of `r` (solved at r.gamma). Exact: Lyapunov equations (5.32)-(5.33);
/// diagonal: the differentiated quadratics (4.40)-(4.41), i.e. (5.30)-(5.31) mode by mode.
void differentiate(const GeneralizedPlant& plant, const ScaledPlant& s, Method method, Riccati& r);

/// The bisection's view of the conditions of Sec. 4.1.2: solve's verdict at one gamma.
using Verdict = std::function<Check(double gamma)>;
/// What the bisection on feasibility found: `lo` infeasible (verdict `fail`), `hi` feasible,
/// hi / lo - 1 <= the tolerance.
struct Bracket {
    double lo = 0.0, hi = 0.0;
    Check fail;
    int steps = 0;  ///< verdicts asked for
    std::vector<std::string> warnings;
};
/// Reliable lower bounds for the bisection (exact method; all zero for the diagonal one; a zero
/// y_are next to a positive x_are means "not computed": gamma_min needs the Y-ARE bound only when
/// the verdict just above the X-ARE bound fails).
struct LowerBounds {
    double x_are = 0.0;  ///< gamma at or below which the X-ARE (4.23) Hamiltonian has an imaginary-axis eigenvalue
    double y_are = 0.0;  ///< the same for the Y-ARE (4.24)
    double frequency_x = 0.0, frequency_y = 0.0;  ///< [rad/s] where these peaks are
    bool available = false;  ///< false: no bound, and no verdict is re-examined (diagonal method)
};
/// Bisection on `verdict` to the relative `p.gamma_tolerance`, assuming feasibility is monotone
/// in gamma, and checking that assumption where a verdict may be a solver artefact:
/// - gamma_min >= max(b.x_are, b.y_are) = L, so lo starts at L (never below it) when L > 0; the
///   first verdict is asked at L (1 + 1e-6): when it holds (and one below L fails), the bracket is
///   [L, L (1 + 1e-6)] after two verdicts, the case where a Riccati existence condition is active;
/// - an infeasible "x_are" / "y_are" verdict at lo above that ARE's own bound is not explained by
///   an imaginary-axis eigenvalue (it may be X, Y growing unbounded, or SB02OD failing), so points
///   between L and lo are tried; a feasible one makes the verdicts non-monotone: that is a warning
///   naming both verdicts, and the bisection goes on below the feasible point (up to 8 rounds; an
///   inconsistency left after them is a warning too).
/// Bounded work: every loop has a cap. Throws NumericalError("gamma_infeasible") when nothing up
/// to p.gamma_max is feasible, "gamma_min_unresolved" when an ARE fails at
/// `max_unexplained_failures` successive gammas of the upward search above its own bound (a
/// solver that cannot resolve the plant, not an imaginary-axis eigenvalue), and
/// "gamma_min_work_limit" after p.max_verdicts verdicts; each names the condition and the gamma.
constexpr int max_unexplained_failures = 4;
Bracket bracket_gamma_min(const Verdict& verdict, const LowerBounds& bounds, const Parameters& p);

struct GammaMin {
    double value = 0.0;
    Vec d;                   ///< d gamma_min / dx
    std::string active;      ///< the condition that sets gamma_min
    double frequency = 0.0;  ///< [rad/s] where the active ARE's Hamiltonian meets the imaginary axis (0: not used)
    /// Riccati solves of gamma_min, all loops together (bracket, root-finder and bisection refinement
    /// share p.max_verdicts; the central differences of an X, Y >= 0 threshold have per-plant caps)
    int bisection_steps = 0;
    std::vector<std::string> warnings;
};
/// Bisection on feasibility to the relative tolerance, then refinement of the active condition
/// to ~1e-13 so that gamma_min (and J) are smooth functions of x, with d gamma_min / dx from
/// the implicit function theorem on the active condition.
/// Throws NumericalError("gamma_infeasible") naming the condition failed at gamma_max.
GammaMin gamma_min(const GeneralizedPlant& plant, const ScaledPlant& s, Method method, const Parameters& p,
                   bool derivatives);

/// Closed loop of the central controller (4.25) with Q = 0 (scaled plant, mapped back by (4.85):
/// A_K = A + g^-2 B1 B1' X + B2~ F + Z L C2~, B_K = -Z L S_y, C_K = S_u^-1 F, F = -B2~'X,
/// L = -Y C2~', Z = (I - g^-2 Y X)^-1) in the coordinates (x, e = x - x_K):
///   A_e = [A + B2~F, -B2~F; -g^-2 B1 B1'X, A + g^-2 B1 B1'X + Z L C2~],
///   B_e = [B1; B1 + Z L D21~], C_e = [C1 + D12~F, -D12~F].
/// Same transfer function w -> z as (4.75)-(4.76) (a constant similarity), but formed without
/// the cancellation A_K - B_K C2 of the huge observer gains (~1e10 at sensor noise 1e-5), which
/// in the (x, x_K) coordinates left ~1e-6 absolute roundoff in the coupling block.
/// dX, dY, dgamma are total derivatives; derivatives by (5.34)-(5.35).
/// When X, Y, dX, dY are all exactly diagonal (the low-authority AREs), the products with them are
/// row and column scalings (O(n^2) per design variable instead of O(n^3)), with the same bits as
/// dense_central_closed_loop.
DClosedLoop central_closed_loop(const GeneralizedPlant& plant, const ScaledPlant& s, double gamma, const Mat& X,
                                const Mat& Y, const std::vector<Mat>& dX, const std::vector<Mat>& dY, const Vec& dgamma);
/// The same closed loop by dense products whatever X and Y are (what central_closed_loop does when
/// one of them is not diagonal); exposed for the test that both paths agree bit for bit.
DClosedLoop dense_central_closed_loop(const GeneralizedPlant& plant, const ScaledPlant& s, double gamma, const Mat& X,
                                      const Mat& Y, const std::vector<Mat>& dX, const std::vector<Mat>& dY,
                                      const Vec& dgamma);

/// The objective of both plugins: gamma_min, gamma, controller, closed loop, J = H2^2.
Evaluation evaluate(const GeneralizedPlant& plant, Method method, const Parameters& p, const EvaluationRequest& request);

}  // namespace flexloc::hinf
