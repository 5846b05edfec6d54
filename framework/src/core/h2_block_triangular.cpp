// Closed-loop H2^2 for a block upper-triangular state matrix (see control.hpp).
//
// Everything is solved in the Schur coordinates of the two diagonal blocks, A11 = U1 S1 U1',
// A22 = U2 S2 U2', U = blkdiag(U1, U2): with A~12 = U1' A12 U2, B~ = U' B, C~ = C U the Gramians
// X = U' L_c U and Y = U' L_o U solve
//   S2 X22 + X22 S2' = -B~2 B~2'
//   S1 X12 + X12 S2' = -(A~12 X22 + B~1 B~2')
//   S1 X11 + X11 S1' = -(A~12 X12' + X12 A~12' + B~1 B~1')
//   S1' Y11 + Y11 S1 = -C~1' C~1
//   S1' Y12 + Y12 S2 = -(Y11 A~12 + C~1' C~2)
//   S2' Y22 + Y22 S2 = -(A~12' Y12 + Y12' A~12 + C~2' C~2)
// by the quasi-triangular Bartels-Stewart solvers of schur_solvers.hpp (the transposed equations
// on the reversed Schur forms), and J = trace(C~ X C~'). No basis change per equation.
//
// Before that each diagonal block is balanced, A11 -> D1^-1 A11 D1, A22 -> D2^-1 A22 D2 (LAPACK
// DGEBAL, JOB = 'S': power-of-two diagonals, exact), as h2_squared balances its A; with
// D = blkdiag(D1, D2), A12 -> D1^-1 A12 D2, B -> D^-1 B, C -> C D, and U = D blkdiag(U1, U2) for
// L_c, D^-1 blkdiag(U1, U2) for L_o. Without it the coprime closed loop of beam_pzt_6_3
// (||A11|| ~ 1e6 from gains ~ alpha^2 against lightly damped modes, plant B2 ~ 4e-3 next to
// C2 ~ 9e4) carried ~6e-7 relative rounding noise in J between designs 1e-9 m apart (now ~1e-10),
// which broke its finite-difference checks. Two n/2 balancings instead of one of the whole A:
// the same accuracy there at half of DGEBAL's cost (~5 % of a coprime_improved evaluation).
#include "core/schur_solvers.hpp"
#include "flexloc/control.hpp"
#include "flexloc/errors.hpp"

#include <fmt/format.h>

#include <cmath>
#include <cstddef>
#include <limits>

namespace flexloc::control {

namespace {

using detail::SchurFactor;

// Work arrays, kept per thread so repeated evaluations do not allocate once the sizes are known.
struct BlockWork {
    SchurFactor f1, f2;
    Mat balanced, a11, a22, A12s, Bs, Cs, X, Y, rhs, rev, row, product;
    Vec balance;  // D
};

// P X + X Q' = R on the Schur forms (transposed = false), or P' X + X Q = R (transposed = true,
// solved on the reversed forms). R in, X out.
void block_sylvester(const SchurFactor& p, const SchurFactor& q, Mat& R, bool transposed, BlockWork& w) {
    if (!transposed) {
        detail::solve_quasi_triangular_sylvester(p.schur, p.blocks, q.schur, q.blocks, R, w.row);
        return;
    }
    w.rev = R.reverse();
    detail::solve_quasi_triangular_sylvester(p.reversed_schur, p.reversed_blocks, q.reversed_schur, q.reversed_blocks,
                                             w.rev, w.row);
    R = w.rev.reverse();
}
// The symmetric case P = Q (R symmetric).
void block_lyapunov(const SchurFactor& p, Mat& R, bool transposed, BlockWork& w) {
    if (!transposed) {
        detail::solve_quasi_triangular_lyapunov(p.schur, p.blocks, R, w.row);
        return;
    }
    w.rev = R.reverse();
    detail::solve_quasi_triangular_lyapunov(p.reversed_schur, p.reversed_blocks, w.rev, w.row);
    R = w.rev.reverse();
}

// Fills w.X, w.Y (the Gramians in Schur coordinates), w.Bs, w.Cs; returns J; sets the abscissa.
double solve_block_gramians(const Mat& A11, const Mat& A12, const Mat& A22, const Mat& B, const Mat& C, BlockWork& w,
                            double& abscissa) {
    const long n1 = A11.rows(), n2 = A22.rows(), n = n1 + n2, m = B.cols(), p = C.rows();
    if (A11.cols() != n1 || A22.cols() != n2 || A12.rows() != n1 || A12.cols() != n2 || B.rows() != n || C.cols() != n)
        throw Error("h2_squared_block_triangular: inconsistent block sizes");
    if (!A11.allFinite() || !A12.allFinite() || !A22.allFinite() || !B.allFinite() || !C.allFinite())
        throw NumericalError("non_finite_input", "h2_squared_block_triangular: non-finite input");
    w.a11 = A11;
    w.a22 = A22;
    w.balance.resize(n);
    w.balance.head(n1) = detail::balance_diagonally(w.a11);
    w.balance.tail(n2) = detail::balance_diagonally(w.a22);
    w.balanced.resize(n1, n2);
    w.balanced = w.balance.head(n1).cwiseInverse().asDiagonal() * A12 * w.balance.tail(n2).asDiagonal();
    w.f1.factor(w.a11, "h2_squared_block_triangular");
    w.f2.factor(w.a22, "h2_squared_block_triangular");
    abscissa = std::max(w.f1.spectral_abscissa(), w.f2.spectral_abscissa());
    const double size = std::max({1.0, w.a11.norm(), w.a22.norm()});
    if (!(abscissa < -100.0 * std::numeric_limits<double>::epsilon() * size))
        throw NumericalError("closed_loop_unstable",
                             fmt::format("h2_squared_block_triangular: A is not stable, max Re(lambda) = {:.6g}", abscissa));
    const Mat &U1 = w.f1.vectors, &U2 = w.f2.vectors;
    const auto d1 = w.balance.head(n1), d2 = w.balance.tail(n2);
    w.product.resize(n1, n2);
    w.product.noalias() = w.balanced * U2;
    w.A12s.resize(n1, n2);
    w.A12s.noalias() = U1.transpose() * w.product;
    // B~ = U' D^-1 B, C~ = C D U.
    w.Bs.resize(n, m);
    w.Bs.topRows(n1).noalias() = U1.transpose() * (d1.cwiseInverse().asDiagonal() * B.topRows(n1));
    w.Bs.bottomRows(n2).noalias() = U2.transpose() * (d2.cwiseInverse().asDiagonal() * B.bottomRows(n2));
    w.Cs.resize(p, n);
    w.Cs.leftCols(n1).noalias() = (C.leftCols(n1) * d1.asDiagonal()) * U1;
    w.Cs.rightCols(n2).noalias() = (C.rightCols(n2) * d2.asDiagonal()) * U2;
    const auto B1 = w.Bs.topRows(n1), B2 = w.Bs.bottomRows(n2);
    const auto C1 = w.Cs.leftCols(n1), C2 = w.Cs.rightCols(n2);
    w.X.resize(n, n);
    w.Y.resize(n, n);
    // Controllability Gramian, block by block from the bottom right.
    w.rhs.resize(n2, n2);
    w.rhs.noalias() = -B2 * B2.transpose();
    block_lyapunov(w.f2, w.rhs, false, w);
    w.X.bottomRightCorner(n2, n2) = w.rhs;
    w.rhs.resize(n1, n2);
    w.rhs.noalias() = -B1 * B2.transpose();
    w.rhs.noalias() -= w.A12s * w.X.bottomRightCorner(n2, n2);
    block_sylvester(w.f1, w.f2, w.rhs, false, w);
    w.X.topRightCorner(n1, n2) = w.rhs;
    w.X.bottomLeftCorner(n2, n1) = w.rhs.transpose();
    w.product.resize(n1, n1);
    w.product.noalias() = w.A12s * w.X.topRightCorner(n1, n2).transpose();
    w.rhs.resize(n1, n1);
    w.rhs = -(w.product + w.product.transpose());
    w.rhs.noalias() -= B1 * B1.transpose();
    block_lyapunov(w.f1, w.rhs, false, w);
    w.X.topLeftCorner(n1, n1) = w.rhs;
    // Observability Gramian, block by block from the top left.
    w.rhs.resize(n1, n1);
    w.rhs.noalias() = -C1.transpose() * C1;
    block_lyapunov(w.f1, w.rhs, true, w);
    w.Y.topLeftCorner(n1, n1) = w.rhs;
    w.rhs.resize(n1, n2);
    w.rhs.noalias() = -C1.transpose() * C2;
    w.rhs.noalias() -= w.Y.topLeftCorner(n1, n1) * w.A12s;
    block_sylvester(w.f1, w.f2, w.rhs, true, w);
    w.Y.topRightCorner(n1, n2) = w.rhs;
    w.Y.bottomLeftCorner(n2, n1) = w.rhs.transpose();
    w.product.resize(n2, n2);
    w.product.noalias() = w.A12s.transpose() * w.Y.topRightCorner(n1, n2);
    w.rhs.resize(n2, n2);
    w.rhs = -(w.product + w.product.transpose());
    w.rhs.noalias() -= C2.transpose() * C2;
    block_lyapunov(w.f2, w.rhs, true, w);
    w.Y.bottomRightCorner(n2, n2) = w.rhs;
    if (!w.X.allFinite() || !w.Y.allFinite())
        throw NumericalError("lyapunov_singular", "h2_squared_block_triangular: a Gramian is not finite");
    w.product.resize(p, n);
    w.product.noalias() = w.Cs * w.X;
    return w.product.cwiseProduct(w.Cs).sum();
}

// M -> U M U' for U = blkdiag(U1, U2), block by block; `tmp` is scratch.
void to_original_basis(const Mat& U1, const Mat& U2, const Mat& M, Mat& out, Mat& tmp) {
    const long n1 = U1.rows(), n2 = U2.rows();
    out.resize(n1 + n2, n1 + n2);
    const Mat* U[2] = {&U1, &U2};
    const long off[2] = {0, n1}, len[2] = {n1, n2};
    for (int i = 0; i < 2; ++i)
        for (int j = 0; j < 2; ++j) {
            tmp.resize(len[i], len[j]);
            tmp.noalias() = *U[i] * M.block(off[i], off[j], len[i], len[j]);
            out.block(off[i], off[j], len[i], len[j]).noalias() = tmp * U[j]->transpose();
        }
}

}  // namespace

H2Result h2_squared_block_triangular(const Mat& A11, const Mat& A12, const Mat& A22, const Mat& B, const Mat& C,
                                     const std::vector<Mat>& dA, const std::vector<Mat>& dB, const std::vector<Mat>& dC) {
    thread_local BlockWork w;
    H2Result r;
    r.J = solve_block_gramians(A11, A12, A22, B, C, w, r.spectral_abscissa);
    // L_c = D U X U' D, L_o = D^-1 U Y U' D^-1.
    to_original_basis(w.f1.vectors, w.f2.vectors, w.X, r.Lc, w.product);
    to_original_basis(w.f1.vectors, w.f2.vectors, w.Y, r.Lo, w.product);
    r.Lc = (w.balance.asDiagonal() * (0.5 * (r.Lc + r.Lc.transpose())) * w.balance.asDiagonal()).eval();
    r.Lo = (w.balance.cwiseInverse().asDiagonal() * (0.5 * (r.Lo + r.Lo.transpose())) *
            w.balance.cwiseInverse().asDiagonal())
               .eval();
    // dJ = 2 <dA, L_o L_c> + 2 <dB, L_o B> + 2 <dC, C L_c> (the adjoint formula of h2_squared).
    const std::size_t nd = std::max({dA.size(), dB.size(), dC.size()});
    r.gradient = Vec::Zero(static_cast<Eigen::Index>(nd));
    if (nd == 0) return r;
    const Mat Lo_Lc = r.Lo * r.Lc, Lo_B = r.Lo * B, C_Lc = C * r.Lc;
    for (std::size_t k = 0; k < nd; ++k) {
        double d = 0.0;
        if (k < dA.size() && dA[k].size()) d += dA[k].cwiseProduct(Lo_Lc).sum();
        if (k < dB.size() && dB[k].size()) d += dB[k].cwiseProduct(Lo_B).sum();
        if (k < dC.size() && dC[k].size()) d += dC[k].cwiseProduct(C_Lc).sum();
        r.gradient[static_cast<Eigen::Index>(k)] = 2.0 * d;
    }
    return r;
}

H2Sensitivities h2_sensitivities_block_triangular(const Mat& A11, const Mat& A12, const Mat& A22, const Mat& B,
                                                  const Mat& C, bool sensitivities) {
    thread_local BlockWork w;
    H2Sensitivities s;
    s.J = solve_block_gramians(A11, A12, A22, B, C, w, s.spectral_abscissa);
    if (!sensitivities) return s;
    const long n1 = A11.rows(), n2 = A22.rows(), n = n1 + n2;
    const Mat &U1 = w.f1.vectors, &U2 = w.f2.vectors;
    // With the balancing D: J_A = 2 L_o L_c = 2 D^-1 U (Y X) U' D, J_B = 2 L_o B = 2 D^-1 U (Y B~),
    // J_C = 2 C L_c = 2 (C~ X) U' D.
    const Vec& d = w.balance;
    const Vec d_inv = d.cwiseInverse();
    Mat YX(n, n);
    YX.noalias() = 2.0 * w.Y * w.X;
    to_original_basis(U1, U2, YX, s.J_A, w.product);
    s.J_A = d_inv.asDiagonal() * s.J_A * d.asDiagonal();
    w.rhs.resize(n, B.cols());
    w.rhs.noalias() = 2.0 * w.Y * w.Bs;
    s.J_B.resize(n, B.cols());
    s.J_B.topRows(n1).noalias() = U1 * w.rhs.topRows(n1);
    s.J_B.bottomRows(n2).noalias() = U2 * w.rhs.bottomRows(n2);
    s.J_B = d_inv.asDiagonal() * s.J_B;
    w.rhs.resize(C.rows(), n);
    w.rhs.noalias() = 2.0 * w.Cs * w.X;
    s.J_C.resize(C.rows(), n);
    s.J_C.leftCols(n1).noalias() = w.rhs.leftCols(n1) * U1.transpose();
    s.J_C.rightCols(n2).noalias() = w.rhs.rightCols(n2) * U2.transpose();
    s.J_C = s.J_C * d.asDiagonal();
    return s;
}

}  // namespace flexloc::control
