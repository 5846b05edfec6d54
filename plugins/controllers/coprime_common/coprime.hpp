// The improved coprime controller (Sec. 4.2) on the block-diagonalized generalized plant, with
// the control/filter ARE solutions (4.9)-(4.10) either diagonal (4.71)-(4.72) or exact (SLICOT),
// and all derivatives with respect to the design vector.
#pragma once

#include <limits>

#include "flexloc/closed_loop.hpp"
#include "flexloc/control.hpp"
#include "flexloc/controller.hpp"
#include "flexloc/options.hpp"

#include <memory>
#include <string>
#include <vector>

namespace flexloc::coprime {

struct Parameters {
    double alpha = 100.0;  ///< plant augmentation P_a = alpha P_yu (Fig. 4.1)
    double beta = 1.02;    ///< gamma = beta gamma_min, beta > 1 (suboptimal design)
};

/// The `alpha` and `beta` options of the coprime plugins, declared on any struct P with members
/// alpha and beta (Parameters here, hiramoto::Parameters).
template <class P>
Options<P>& add_alpha_beta(Options<P>& o) {
    o.real("alpha", &P::alpha, "", "plant augmentation P_a = alpha P_yu (Fig. 4.1): larger rejects disturbances harder")
        .above(0.0);
    o.real("beta", &P::beta, "", "suboptimality gamma = beta gamma_min").above(1.0);
    return o;
}
/// The options of coprime_improved and coprime_exact.
inline Options<Parameters> options() {
    Options<Parameters> o;
    return add_alpha_beta(o);
}

enum class AreSolution { diagonal, exact };

/// S, T: solutions of (4.9) and (4.10) with derivatives.
struct AreSolutions {
    DMat S, T;
    /// exact_ares: A - B2 C_K at the returned S (C_K = control_gain(B2, S, alpha^2), formed as the
    /// observer closed loop forms it), factored with diagonal balancing for (5.28); evaluate hands
    /// it to the closed loop (ObserverGains::A11_factor), which then needs no Schur form of its own.
    std::shared_ptr<const control::LyapunovSolver> control_closed_loop;
};

/// C_K = alpha^2 B2' S of (4.77), as design_controller forms it.
Mat control_gain(const Mat& B2, const Mat& S, double alpha_squared);

/// Diagonal solutions (4.71)-(4.72) from the diagonal Gramians of (A, B2) and (C2, A).
/// Where l_c = 0 (a state u cannot reach) s_i does not enter the controller and is set to 0.
AreSolutions diagonal_ares(const GeneralizedPlant& plant, double alpha);
/// Exact stabilizing solutions (SLICOT) with derivatives from the Lyapunov equations (5.28)-(5.29).
AreSolutions exact_ares(const GeneralizedPlant& plant, double alpha);

struct Design {
    ControllerMatrices K;
    double gamma_min = 0.0;  ///< (1 + lambda_max(S T))^(1/2)
    double gamma = 0.0;      ///< beta gamma_min
    Vec d_gamma_min;         ///< d gamma_min / dx (Sec. 5.9)
    double lambda_gap = 1.0; ///< (lambda_1 - lambda_2) / lambda_1 of S T: small means J has a kink nearby
    /// Distance in x (design-variable units) to where lambda_1 and lambda_2 cross, to first order:
    /// (lambda_1 - lambda_2) / |grad(lambda_1 - lambda_2)|; infinite without derivatives.
    double crossing_distance = std::numeric_limits<double>::infinity();
};

/// The eigenvalues of S T cross this close to x (design-variable units) or closer: the largest step
/// check-gradient starts from (2e-3 on a unit scale) straddles the kink of gamma_min and J there.
inline constexpr double kCrossingWarningDistance = 2e-3;

/// How design_controller computes: `automatic` takes the diagonal shortcut (vector operations on
/// the diagonals of S, T, W, W^-T T) when S, T and all their tangents are diagonal, `dense` always
/// uses the general n x n formulas (tests compare the two).
enum class DesignPath { automatic, dense };

/// What design_controller forms: `full` ControllerMatrices (A_K and its derivatives too), or the
/// `gains` B_K, C_K with derivatives alone (K.AK left empty) for evaluate_observer_closed_loop's
/// ObserverGains, which implies A_K = A - B2 C_K + B_K C2: no n x n dA_K per design variable.
enum class ControllerForm { full, gains };

/// Controller (4.77): W = (1 - gamma^2) I + S T, A_K = A - alpha^2 B2 B2' S + gamma^2 W^-T T C2' C2,
/// B_K = gamma^2 W^-T T C2', C_K = alpha^2 B2' S.
Design design_controller(const GeneralizedPlant& plant, const AreSolutions& are, const Parameters& p,
                         DesignPath path = DesignPath::automatic, ControllerForm form = ControllerForm::full);

/// Tables 6.3-6.5 as Evaluation::tables "table_6_3" (controllability Gramians of (A, B1) and
/// (A, B2)), "table_6_4" (observability Gramians of (C1, A) and (C2, A)) and "table_6_5" (CARE and
/// FARE solutions): the diagonal entries of the exact ones next to the diagonal approximations,
/// one row per state (state_labels).
void fill_tables(const GeneralizedPlant& plant, double alpha, Evaluation& ev);

/// The coprime plugins' ControllerObjective::instability_hint (their alpha and beta).
std::string instability_hint();

/// The objective of coprime_improved / coprime_exact: design, close the loop, J = H2^2.
Evaluation evaluate(const GeneralizedPlant& plant, const Parameters& p, AreSolution kind,
                    const EvaluationRequest& request);

}  // namespace flexloc::coprime
