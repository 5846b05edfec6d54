// flexloc SDK: control numerics a controller plugin builds on. Exact solvers come from SLICOT;
// everything returns or throws, never a silent NaN.
#pragma once

#include "flexloc/plant.hpp"
#include "flexloc/types.hpp"

namespace flexloc::control {

/// X with A X + X A' + Q = 0 (SLICOT SB03MD). A must be stable; Q symmetric.
/// Throws NumericalError("lyapunov_singular") when A has eigenvalues with lambda_i + lambda_j ~ 0.
Mat lyapunov(const Mat& A, const Mat& Q);

/// Stabilizing X = X' >= 0 with A' X + X A - X G X + Q = 0 (SLICOT SB02MD, Schur method);
/// G = B R^-1 B' and Q symmetric positive semidefinite.
/// Throws NumericalError("care_no_stabilizing_solution") when there is none.
Mat care(const Mat& A, const Mat& G, const Mat& Q);

/// Stabilizing X of A'X + XA - (XB + L) R^-1 (B'X + L') + Q = 0 without forming R^-1
/// (SLICOT SB02OD, generalized Schur method on the extended pencil): use it when R is badly
/// scaled. Throws NumericalError("care_no_stabilizing_solution").
Mat care(const Mat& A, const Mat& B, const Mat& Q, const Mat& R, const Mat& L);

/// max Re(lambda(A)).
double spectral_abscissa(const Mat& A);

/// H-infinity norm of (A, B, C, D) (SLICOT AB13DD); A must be stable.
double hinf_norm(const Mat& A, const Mat& B, const Mat& C, const Mat& D);

/// Closed-loop H2^2 = trace(C L_c C'), A L_c + L_c A' + B B' = 0 (3.21), and its directional
/// derivatives by one adjoint Gramian L_o (A' L_o + L_o A + C' C = 0):
///   dJ = trace(L_o (dA L_c + L_c dA' + dB B' + B dB')) + 2 trace(dC L_c C').
/// dA, dB, dC may be empty (no gradient). D must be zero (else H2 is infinite): throws
/// NumericalError("h2_feedthrough"); an unstable A throws NumericalError("closed_loop_unstable").
struct H2Result {
    double J = 0.0;
    Vec gradient;
    Mat Lc, Lo;
};
H2Result h2_squared(const Mat& A, const Mat& B, const Mat& C, const std::vector<Mat>& dA,
                    const std::vector<Mat>& dB, const std::vector<Mat>& dC);

}  // namespace flexloc::control
