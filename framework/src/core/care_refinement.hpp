// Internal (not SDK): control::refine_care with its options and what it did, for the tests that
// compare its steps on double Schur forms with the long-double reference.
#pragma once

#include "core/schur_solvers.hpp"
#include "flexloc/control.hpp"

namespace flexloc::control::detail {

/// How control::refine_care takes its Newton (Kleinman) steps.
/// `double_steps`: on double-precision Schur forms of A - G X (residuals in long double), the
/// result then judged on one final Schur form (see `long_double_judgment`); false: the reference, every step on its own
/// long-double Schur form (refine_care's fallback when a form says "not stable").
/// `simplified` (double steps only): a full step factors A - G X anew; a simplified step solves
/// on the last form, which is kept after a full step that cut the correction ||E||_F by at least
/// `simplified_after` (the first step: the residual) and while each simplified step cuts it by
/// `simplified_contraction` (once it has, also at the residual floor of 1e-12, where steps only
/// wander). A simplified step that does not is taken again as a full step.
/// `long_double_judgment` (double steps only): the result judged on a long-double Schur form of
/// A - G X (the form care_derivatives then solves on) instead of a double one whose solves are
/// refined against long-double residuals (the default; docs/numerics.md).
struct CareNewtonOptions {
    bool double_steps = true, simplified = true, long_double_judgment = false;
    double simplified_after = 1e-2, simplified_contraction = 1e-1;
};

/// What one refine_care did: Schur forms computed per precision (the final one of A - G X at the
/// returned X included: double by default, long double with `long_double_judgment` or after a
/// repetition), and whether the double-precision steps were repeated in long double.
struct CareRefinementWork {
    int long_double_factorizations = 0, double_factorizations = 0;
    bool repeated_in_long_double = false;
};

CareRefinement refine_care(const Mat& A, const Mat& P, const Mat& N, const Mat& M, const Mat& X0, int max_steps,
                           const CareNewtonOptions& options, CareRefinementWork* work = nullptr);

/// S E + E S' = C as care_derivatives solves it (S = (A - G X)'): on a double Schur form of S,
/// refined against long-double residuals, else (no double form, a solve not finite, or
/// corrections that stall above 1e-8 ||E||) on S's long-double Schur form; `long_double` says
/// whether that form was used. False when no solution is finite.
bool solve_newton_operator(const LongMat& S, const LongMat& C, LongMat& E, bool& long_double);

/// Whether care_derivatives(A, P, N, M, X, ...) on this thread would reuse refine_care's final
/// Schur form (X the solution refine_care returned for this A, P, N, M, one of the
/// last two refined).
bool has_refined_factorization(const Mat& A, const Mat& P, const Mat& N, const Mat& M, const Mat& X);

}  // namespace flexloc::control::detail
