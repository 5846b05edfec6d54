// flexloc SDK: matrices in double-double (an unevaluated sum hi + lo of two doubles) and
// compensated products, for sums of large, nearly cancelling matrix products: the residuals of
// h2_squared's Gramian refinement, the right-hand sides of the ARE derivatives (5.28)-(5.29).
//
// The products use the error-free transformations TwoProduct (by FMA: a b = p + e exactly) and
// TwoSum (Knuth: a + b = s + e exactly), accumulated as in Ogita, Rump and Oishi's Dot2: each
// entry of A X is as accurate as if computed in twice the working precision, i.e. its error is
// about eps |(A X)_ij| + n eps^2 (|A| |X|)_ij, with eps = 2^-53. Long double (x87, 64-bit
// mantissa) gives n 2^-64 (|A| |X|)_ij and does not vectorize; this runs on the vector units.
#pragma once

#include "flexloc/types.hpp"

namespace flexloc::control {

/// hi + lo, entrywise; lo empty means zero.
struct DoubleDoubleMat {
    Mat hi, lo;
};

/// P = A X to double-double accuracy (P.hi + P.lo), A r x k and X k x c in double; the lo part
/// of X (if any) is multiplied in double precision (its products are eps^2-small already).
void double_double_product(const Mat& A, const DoubleDoubleMat& X, DoubleDoubleMat& P);
/// The same with A in double-double (A.lo X.hi in double precision).
void double_double_product(const DoubleDoubleMat& A, const DoubleDoubleMat& X, DoubleDoubleMat& P);

/// X' (both parts).
DoubleDoubleMat transposed(const DoubleDoubleMat& X);

/// Y <- Y + factor X in double-double (factor X by TwoProduct: exact up to the lo parts).
void add_to_double_double(DoubleDoubleMat& Y, const DoubleDoubleMat& X, double factor = 1.0);

/// R = P + P' + Q rounded to double (P, Q square, Q symmetric or empty = zero): the residual of
/// a Lyapunov equation A L + L A' + Q = 0 with P = A L, whose terms cancel to many digits. R is
/// exactly symmetric.
void symmetric_residual(const DoubleDoubleMat& P, const DoubleDoubleMat& Q, Mat& R);

/// L <- L + E in double-double (E in double; L.lo is sized on first use). Symmetric L and E give
/// a symmetric result.
void add_to_double_double(DoubleDoubleMat& L, const Mat& E);

/// <X, Y> = sum_ij X_ij Y_ij to double-double accuracy, rounded to double.
double double_double_inner(const DoubleDoubleMat& X, const DoubleDoubleMat& Y);

}  // namespace flexloc::control
