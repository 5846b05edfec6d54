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
// on the reversed Schur forms; the Sylvester equations by LAPACK DTRSYL3 from 150 states, see
// SchurFactor::lapack_sylvester_from), and J = trace(C~ X C~'). No basis change per equation.
//
// Before that each diagonal block is balanced, A11 -> D1^-1 A11 D1, A22 -> D2^-1 A22 D2 (LAPACK
// DGEBAL, JOB = 'S': power-of-two diagonals, exact), as h2_squared balances its A; with
// D = blkdiag(D1, D2), A12 -> D1^-1 A12 D2, B -> D^-1 B, C -> C D, and U = D blkdiag(U1, U2) for
// L_c, D^-1 blkdiag(U1, U2) for L_o. Without it the coprime closed loop of beam_pzt_6_3
// (||A11|| ~ 1e6 from gains ~ alpha^2 against lightly damped modes, plant B2 ~ 4e-3 next to
// C2 ~ 9e4) carried ~6e-7 relative rounding noise in J between designs 1e-9 m apart (now ~1e-10),
// which broke its finite-difference checks. Two n/2 balancings instead of one of the whole A:
// the same accuracy there at half of DGEBAL's cost (~5 % of a coprime_improved evaluation).
//
// The observer closed loop (closed_loop.cpp) couples the blocks through A12 = B2 C_K of rank m:
// solve_low_rank keeps it as F~ G~ = (U1' D1^-1 F)(G D2 U2), and needs J_A only in products with
// thin matrices, J_A W = 2 D^-1 U Y (X (U' D W)), so no n^3 work is left but the two Schur forms
// and the six quasi-triangular solves (docs/performance.md, branch `thingrad`).
#include "core/h2_block_triangular.hpp"

#include "flexloc/control.hpp"
#include "flexloc/errors.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>

namespace flexloc::control {

namespace detail {

namespace {

using Work = BlockTriangularH2::Work;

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

// Z = U' D^e M (e = 1, or -1 with `inverse`) for thin M, block by block.
void thin_to_schur(const Work& w, const Mat& M, bool inverse, Mat& Z) {
    const long n1 = w.f1.vectors.rows(), n2 = w.f2.vectors.rows();
    const Vec scale = inverse ? Vec(w.balance.cwiseInverse()) : w.balance;
    Z.resize(n1 + n2, M.cols());
    Z.topRows(n1).noalias() = w.f1.vectors.transpose() * (scale.head(n1).asDiagonal() * M.topRows(n1));
    Z.bottomRows(n2).noalias() = w.f2.vectors.transpose() * (scale.tail(n2).asDiagonal() * M.bottomRows(n2));
}
// out = 2 D^e U Z (e = 1, or -1 with `inverse`), block by block.
void thin_from_schur(const Work& w, const Mat& Z, bool inverse, Mat& out) {
    const long n1 = w.f1.vectors.rows(), n2 = w.f2.vectors.rows();
    out.resize(n1 + n2, Z.cols());
    out.topRows(n1).noalias() = w.f1.vectors * Z.topRows(n1);
    out.bottomRows(n2).noalias() = w.f2.vectors * Z.bottomRows(n2);
    const Vec scale = inverse ? Vec(2.0 * w.balance.cwiseInverse()) : Vec(2.0 * w.balance);
    out = scale.asDiagonal() * out;
}

}  // namespace

void BlockTriangularH2::factor_blocks(const Mat& A11, const Mat& A22, const Mat& B, const Mat& C, long coupling_rows,
                                      long coupling_cols, const LyapunovSolver* A11_factor) {
    Work& w = w_;
    have_YX_ = false;
    have_YX_block_[0][0] = have_YX_block_[0][1] = have_YX_block_[1][0] = have_YX_block_[1][1] = false;
    const long n1 = A11.rows(), n2 = A22.rows(), n = n1 + n2, m = B.cols(), p = C.rows();
    if (A11.cols() != n1 || A22.cols() != n2 || coupling_rows != n1 || coupling_cols != n2 || B.rows() != n ||
        C.cols() != n)
        throw Error("h2_squared_block_triangular: inconsistent block sizes");
    if (!A11.allFinite() || !A22.allFinite() || !B.allFinite() || !C.allFinite())
        throw NumericalError("non_finite_input", "h2_squared_block_triangular: non-finite input");
    // A factor of exactly this A11, balanced as here: the same D, form and vectors as factoring it
    // again (DGEBAL and the Schur form are deterministic), at the cost of a copy.
    reused_A11_factor_ = A11_factor && A11_factor->balancing() == Balancing::diagonal &&
                         A11_factor->matrix().rows() == A11.rows() && A11_factor->matrix().cols() == A11.cols() &&
                         A11_factor->matrix() == A11;  // sizes first: Eigen's == asserts them only in Debug
    w.balance.resize(n);
    if (reused_A11_factor_) {
        w.a11 = LyapunovSolverAccess::balanced(*A11_factor);
        w.balance.head(n1) = LyapunovSolverAccess::balance(*A11_factor);
        w.f1 = LyapunovSolverAccess::schur(*A11_factor);
    } else {
        w.a11 = A11;
        w.balance.head(n1) = balance_diagonally(w.a11);
        w.f1.factor(w.a11, "h2_squared_block_triangular");
    }
    w.a22 = A22;
    w.balance.tail(n2) = balance_diagonally(w.a22);
    w.f2.factor(w.a22, "h2_squared_block_triangular");
    abscissa_ = std::max(w.f1.spectral_abscissa(), w.f2.spectral_abscissa());
    const double size = std::max({1.0, w.a11.norm(), w.a22.norm()});
    if (!(abscissa_ < -100.0 * std::numeric_limits<double>::epsilon() * size))
        throw NumericalError("closed_loop_unstable",
                             fmt::format("h2_squared_block_triangular: A is not stable, max Re(lambda) = {:.6g}", abscissa_));
    const Mat &U1 = w.f1.vectors, &U2 = w.f2.vectors;
    const auto d1 = w.balance.head(n1), d2 = w.balance.tail(n2);
    // B~ = U' D^-1 B, C~ = C D U.
    w.Bs.resize(n, m);
    w.Bs.topRows(n1).noalias() = U1.transpose() * (d1.cwiseInverse().asDiagonal() * B.topRows(n1));
    w.Bs.bottomRows(n2).noalias() = U2.transpose() * (d2.cwiseInverse().asDiagonal() * B.bottomRows(n2));
    w.Cs.resize(p, n);
    w.Cs.leftCols(n1).noalias() = (C.leftCols(n1) * d1.asDiagonal()) * U1;
    w.Cs.rightCols(n2).noalias() = (C.rightCols(n2) * d2.asDiagonal()) * U2;
}

double BlockTriangularH2::solve(const Mat& A11, const Mat& A12, const Mat& A22, const Mat& B, const Mat& C) {
    if (!A12.allFinite()) throw NumericalError("non_finite_input", "h2_squared_block_triangular: non-finite input");
    factor_blocks(A11, A22, B, C, A12.rows(), A12.cols());
    Work& w = w_;
    const long n1 = A11.rows(), n2 = A22.rows();
    const auto d1 = w.balance.head(n1), d2 = w.balance.tail(n2);
    w.balanced.resize(n1, n2);
    w.balanced = d1.cwiseInverse().asDiagonal() * A12 * d2.asDiagonal();
    w.product.resize(n1, n2);
    w.product.noalias() = w.balanced * w.f2.vectors;
    w.A12s.resize(n1, n2);
    w.A12s.noalias() = w.f1.vectors.transpose() * w.product;
    return solve_gramians(false);
}

double BlockTriangularH2::solve_low_rank(const Mat& A11, const Mat& F, const Mat& G, const Mat& A22, const Mat& B,
                                         const Mat& C, const LyapunovSolver* A11_factor) {
    if (F.cols() != G.rows()) throw Error("h2_squared_block_triangular: inconsistent coupling factors");
    if (!F.allFinite() || !G.allFinite())
        throw NumericalError("non_finite_input", "h2_squared_block_triangular: non-finite input");
    factor_blocks(A11, A22, B, C, F.rows(), G.cols(), A11_factor);
    Work& w = w_;
    const long n1 = A11.rows(), n2 = A22.rows();
    const auto d1 = w.balance.head(n1), d2 = w.balance.tail(n2);
    // D1^-1 F G D2 = (D1^-1 F)(G D2): F~ = U1' D1^-1 F, G~ = G D2 U2.
    w.Fs.resize(n1, F.cols());
    w.Fs.noalias() = w.f1.vectors.transpose() * (d1.cwiseInverse().asDiagonal() * F);
    w.Gs.resize(G.rows(), n2);
    w.Gs.noalias() = (G * d2.asDiagonal()) * w.f2.vectors;
    const bool low_rank = 2 * F.cols() < std::min(n1, n2);
    if (!low_rank) {
        w.A12s.resize(n1, n2);
        w.A12s.noalias() = w.Fs * w.Gs;
    }
    return solve_gramians(low_rank);
}

// Fills w.X, w.Y (the Gramians in Schur coordinates); returns J. A~12 = w.A12s, or w.Fs w.Gs
// with `low_rank` (each product with it then through the r columns of w.Fs).
double BlockTriangularH2::solve_gramians(bool low_rank) {
    Work& w = w_;
    const long n1 = w.f1.vectors.rows(), n2 = w.f2.vectors.rows(), n = n1 + n2, p = w.Cs.rows();
    const auto B1 = w.Bs.topRows(n1), B2 = w.Bs.bottomRows(n2);
    const auto C1 = w.Cs.leftCols(n1), C2 = w.Cs.rightCols(n2);
    w.X.resize(n, n);
    w.Y.resize(n, n);
    // Controllability Gramian, block by block from the bottom right.
    w.rhs.resize(n2, n2);
    w.rhs.noalias() = -B2 * B2.transpose();
    w.f2.solve_lyapunov(w.rhs, false, w.row);
    w.X.bottomRightCorner(n2, n2) = w.rhs;
    w.rhs.resize(n1, n2);
    w.rhs.noalias() = -B1 * B2.transpose();
    if (low_rank) {
        w.thin.noalias() = w.Gs * w.X.bottomRightCorner(n2, n2);
        w.rhs.noalias() -= w.Fs * w.thin;
    } else {
        w.rhs.noalias() -= w.A12s * w.X.bottomRightCorner(n2, n2);
    }
    solve_sylvester(w.f1, w.f2, w.rhs, false, w.row, w.rev);
    w.X.topRightCorner(n1, n2) = w.rhs;
    w.X.bottomLeftCorner(n2, n1) = w.rhs.transpose();
    w.product.resize(n1, n1);
    if (low_rank) {
        w.thin.noalias() = w.Gs * w.X.topRightCorner(n1, n2).transpose();
        w.product.noalias() = w.Fs * w.thin;
    } else {
        w.product.noalias() = w.A12s * w.X.topRightCorner(n1, n2).transpose();
    }
    w.rhs.resize(n1, n1);
    w.rhs = -(w.product + w.product.transpose());
    w.rhs.noalias() -= B1 * B1.transpose();
    w.f1.solve_lyapunov(w.rhs, false, w.row);
    w.X.topLeftCorner(n1, n1) = w.rhs;
    // Observability Gramian, block by block from the top left.
    w.rhs.resize(n1, n1);
    w.rhs.noalias() = -C1.transpose() * C1;
    w.f1.solve_lyapunov(w.rhs, true, w.row);
    w.Y.topLeftCorner(n1, n1) = w.rhs;
    w.rhs.resize(n1, n2);
    w.rhs.noalias() = -C1.transpose() * C2;
    if (low_rank) {
        w.thin.noalias() = w.Y.topLeftCorner(n1, n1) * w.Fs;
        w.rhs.noalias() -= w.thin * w.Gs;
    } else {
        w.rhs.noalias() -= w.Y.topLeftCorner(n1, n1) * w.A12s;
    }
    solve_sylvester(w.f1, w.f2, w.rhs, true, w.row, w.rev);
    w.Y.topRightCorner(n1, n2) = w.rhs;
    w.Y.bottomLeftCorner(n2, n1) = w.rhs.transpose();
    w.product.resize(n2, n2);
    if (low_rank) {
        w.thin.noalias() = w.Fs.transpose() * w.Y.topRightCorner(n1, n2);
        w.product.noalias() = w.Gs.transpose() * w.thin;
    } else {
        w.product.noalias() = w.A12s.transpose() * w.Y.topRightCorner(n1, n2);
    }
    w.rhs.resize(n2, n2);
    w.rhs = -(w.product + w.product.transpose());
    w.rhs.noalias() -= C2.transpose() * C2;
    w.f2.solve_lyapunov(w.rhs, true, w.row);
    w.Y.bottomRightCorner(n2, n2) = w.rhs;
    if (!w.X.allFinite() || !w.Y.allFinite())
        throw NumericalError("lyapunov_singular", "h2_squared_block_triangular: a Gramian is not finite");
    w.product.resize(p, n);
    w.product.noalias() = w.Cs * w.X;
    return w.product.cwiseProduct(w.Cs).sum();
}

void BlockTriangularH2::form_YX() {
    if (have_YX_) return;
    if (!have_YX_block_[0][0] && !have_YX_block_[0][1] && !have_YX_block_[1][0] && !have_YX_block_[1][1]) {
        w_.YX.resize(w_.X.rows(), w_.X.cols());
        w_.YX.noalias() = w_.Y * w_.X;
    } else {
        for (int i = 0; i < 2; ++i)
            for (int j = 0; j < 2; ++j) form_YX_block(i, j);
    }
    have_YX_ = true;
}

void BlockTriangularH2::form_YX_block(int i, int j) {
    if (have_YX_ || have_YX_block_[i][j]) return;
    Work& w = w_;
    const long n1 = w.f1.vectors.rows(), n2 = w.f2.vectors.rows();
    const long offset[2] = {0, n1}, size[2] = {n1, n2};
    if (w.YX.rows() != n1 + n2 || w.YX.cols() != n1 + n2) w.YX.resize(n1 + n2, n1 + n2);
    blas_block_product(w.Y.middleRows(offset[i], size[i]), 'N', w.X.middleCols(offset[j], size[j]), 'N',
                       w.YX.block(offset[i], offset[j], size[i], size[j]));
    have_YX_block_[i][j] = true;
    have_YX_ = have_YX_block_[0][0] && have_YX_block_[0][1] && have_YX_block_[1][0] && have_YX_block_[1][1];
}

void BlockTriangularH2::sensitivity_products(const Mat& W, const Mat& V, Mat& JA_W, Mat& JAt_V) {
    Work& w = w_;
    const long n = w.X.rows();
    // J_A W = 2 D^-1 U Y X U' D W, J_A' V = 2 D U X Y U' D^-1 V: per column 3 n^2 through X and Y
    // (n1 = n2), 2 n^2 through Y X, which costs n^3 to form.
    if (W.cols() + V.cols() > n) form_YX();
    thin_to_schur(w, W, false, w.thin);
    if (have_YX_) {
        w.thin2.noalias() = w.YX * w.thin;
    } else {
        w.thin2.noalias() = w.X * w.thin;
        w.thin.noalias() = w.Y * w.thin2;
        w.thin2.swap(w.thin);
    }
    thin_from_schur(w, w.thin2, true, JA_W);
    thin_to_schur(w, V, true, w.thin);
    if (have_YX_) {
        w.thin2.noalias() = w.YX.transpose() * w.thin;
    } else {
        w.thin2.noalias() = w.Y * w.thin;
        w.thin.noalias() = w.X * w.thin2;
        w.thin2.swap(w.thin);
    }
    thin_from_schur(w, w.thin2, false, JAt_V);
}

void BlockTriangularH2::sensitivity_rows_product(int rows, bool transposed, const Mat& W1, const Mat& W2, Mat& out,
                                                 bool through_YX) {
    Work& w = w_;
    const long n1 = w.f1.vectors.rows(), n2 = w.f2.vectors.rows();
    const long offset[2] = {0, n1}, size[2] = {n1, n2};
    const Mat* U[2] = {&w.f1.vectors, &w.f2.vectors};
    const Mat* in[2] = {&W1, &W2};
    // An empty block may still carry the column count (0 x k): with both empty, out is k zero columns.
    const long k = W1.size() ? W1.cols() : W2.size() ? W2.cols() : std::max(W1.cols(), W2.cols());
    if ((W1.size() && (W1.rows() != n1 || W1.cols() != k)) || (W2.size() && (W2.rows() != n2 || W2.cols() != k)) ||
        rows < -1 || rows > 1)
        throw Error("BlockTriangularH2::sensitivity_rows_product: inconsistent block sizes");
    const bool by_YX = through_YX || have_YX_;
    // J_A = 2 D^-1 U M U' D and J_A' = 2 D U M' U' D^-1 with M = Y X: Z_j = U_j' D_j^(+-1) W_j, then
    // row block i = 2 D_i^(-+1) U_i sum_j N_ij Z_j with N_ij = M_ij (J_A) or M_ji' (J_A'); without
    // Y X, sum_j N_ij Z_j = Y_i: (X Z) (J_A) or X_i: (Y Z) (J_A', M' = X Y).
    // The products by DGEMM (blas_block_product): at these sizes (beam_modal 10 modes, 16 pairs:
    // 21 x 21 x 16) Eigen's SSE2 GEMM spends more on packing than on its kernel.
    const long n = n1 + n2;
    const int first = rows < 0 ? 0 : rows, last = rows < 0 ? 1 : rows;
    out.resize(rows < 0 ? n1 + n2 : size[rows], k);
    const bool present[2] = {W1.size() != 0, W2.size() != 0};
    if (!present[0] && !present[1]) {  // J_A 0: no product below would write `out`
        out.setZero();
        return;
    }
    Mat* Z = w.schur_inputs;
    for (int j = 0; j < 2; ++j) {
        if (!present[j]) continue;
        const auto d = w.balance.segment(offset[j], size[j]);
        if (transposed)  // w.rev: the solves' scratch, free once they are done
            w.rev = d.cwiseInverse().asDiagonal() * *in[j];
        else
            w.rev = d.asDiagonal() * *in[j];
        Z[j].resize(size[j], k);
        blas_block_product(*U[j], 'T', w.rev, 'N', Z[j]);
    }
    if (!by_YX) {
        const Mat& first_gramian = transposed ? w.Y : w.X;
        w.thin2.resize(n, k);
        double beta = 0.0;
        for (int j = 0; j < 2; ++j)
            if (present[j]) {
                blas_block_product(first_gramian.middleCols(offset[j], size[j]), 'N', Z[j], 'N', w.thin2, 1.0, beta);
                beta = 1.0;
            }
    }
    for (int i = first; i <= last; ++i) {
        w.thin.resize(size[i], k);
        if (by_YX) {
            double beta = 0.0;
            for (int j = 0; j < 2; ++j) {
                if (!present[j]) continue;
                if (transposed) {
                    form_YX_block(j, i);
                    blas_block_product(w.YX.block(offset[j], offset[i], size[j], size[i]), 'T', Z[j], 'N', w.thin, 1.0,
                                       beta);
                } else {
                    form_YX_block(i, j);
                    blas_block_product(w.YX.block(offset[i], offset[j], size[i], size[j]), 'N', Z[j], 'N', w.thin, 1.0,
                                       beta);
                }
                beta = 1.0;
            }
        } else {
            blas_block_product((transposed ? w.X : w.Y).middleRows(offset[i], size[i]), 'N', w.thin2, 'N', w.thin);
        }
        auto block = out.middleRows(rows < 0 ? offset[i] : 0, size[i]);
        blas_block_product(*U[i], 'N', w.thin, 'N', block);
        const auto d = w.balance.segment(offset[i], size[i]);
        if (transposed)
            block = (2.0 * d).asDiagonal() * block;
        else
            block = (2.0 * d.cwiseInverse()).asDiagonal() * block;
    }
}

void BlockTriangularH2::sensitivity_block(int i, int j, Mat& block) {
    Work& w = w_;
    const long n1 = w.f1.vectors.rows(), n2 = w.f2.vectors.rows();
    const long offset[2] = {0, n1}, size[2] = {n1, n2};
    const Mat* U[2] = {&w.f1.vectors, &w.f2.vectors};
    // J_A,ij = 2 Di^-1 Ui (Y X)_ij Uj' Dj, (Y X)_ij formed once per solve: the observer gradient
    // asks for block (1, 0) or (1, 1) twice (its S_A and G22), and on the Y X route
    // sensitivity_rows_product may have formed it already. The basis changes by DGEMM (as there):
    // beam_6_1_fem's evaluation 64.55 -> 64.50 M instructions.
    form_YX_block(i, j);
    w.rhs.resize(size[i], size[j]);
    blas_block_product(*U[i], 'N', w.YX.block(offset[i], offset[j], size[i], size[j]), 'N', w.rhs);
    block.resize(size[i], size[j]);
    blas_block_product(w.rhs, 'N', *U[j], 'T', block);
    block = (2.0 * w.balance.segment(offset[i], size[i]).cwiseInverse()).asDiagonal() * block *
            w.balance.segment(offset[j], size[j]).asDiagonal();
}

void BlockTriangularH2::sensitivity(Mat& J_A) {
    Work& w = w_;
    form_YX();
    // J_A = 2 L_o L_c = 2 D^-1 U (Y X) U' D.
    to_original_basis(w.f1.vectors, w.f2.vectors, w.YX, J_A, w.product);
    J_A = (2.0 * w.balance.cwiseInverse()).asDiagonal() * J_A * w.balance.asDiagonal();
}

void BlockTriangularH2::input_output_sensitivities(Mat& J_B, Mat& J_C, bool J_B_top) {
    Work& w = w_;
    const long n1 = w.f1.vectors.rows(), n2 = w.f2.vectors.rows(), n = n1 + n2;
    const Mat &U1 = w.f1.vectors, &U2 = w.f2.vectors;
    // J_B = 2 L_o B = 2 D^-1 U (Y B~), J_C = 2 C L_c = 2 (C~ X) U' D; the products by DGEMM (as in
    // sensitivity_rows_product).
    const long m = w.Bs.cols(), p = w.Cs.rows();
    if (J_B_top) {
        w.rhs.resize(n, m);
        blas_block_product(w.Y, 'N', w.Bs, 'N', w.rhs, 2.0);
        J_B.resize(n, m);
        blas_block_product(U1, 'N', w.rhs.topRows(n1), 'N', J_B.topRows(n1));
        blas_block_product(U2, 'N', w.rhs.bottomRows(n2), 'N', J_B.bottomRows(n2));
        J_B = w.balance.cwiseInverse().asDiagonal() * J_B;
    } else {
        w.rhs.resize(n2, m);
        blas_block_product(w.Y.bottomRows(n2), 'N', w.Bs, 'N', w.rhs, 2.0);
        J_B.resize(n2, m);
        blas_block_product(U2, 'N', w.rhs, 'N', J_B);
        J_B = w.balance.tail(n2).cwiseInverse().asDiagonal() * J_B;
    }
    w.rhs.resize(p, n);
    blas_block_product(w.Cs, 'N', w.X, 'N', w.rhs, 2.0);
    J_C.resize(p, n);
    blas_block_product(w.rhs.leftCols(n1), 'N', U1, 'T', J_C.leftCols(n1));
    blas_block_product(w.rhs.rightCols(n2), 'N', U2, 'T', J_C.rightCols(n2));
    J_C = J_C * w.balance.asDiagonal();
}

void BlockTriangularH2::gramians(Mat& Lc, Mat& Lo) {
    Work& w = w_;
    // L_c = D U X U' D, L_o = D^-1 U Y U' D^-1.
    to_original_basis(w.f1.vectors, w.f2.vectors, w.X, Lc, w.product);
    to_original_basis(w.f1.vectors, w.f2.vectors, w.Y, Lo, w.product);
    Lc = (w.balance.asDiagonal() * (0.5 * (Lc + Lc.transpose())) * w.balance.asDiagonal()).eval();
    Lo = (w.balance.cwiseInverse().asDiagonal() * (0.5 * (Lo + Lo.transpose())) * w.balance.cwiseInverse().asDiagonal())
             .eval();
}

}  // namespace detail

H2Result h2_squared_block_triangular(const Mat& A11, const Mat& A12, const Mat& A22, const Mat& B, const Mat& C,
                                     const std::vector<Mat>& dA, const std::vector<Mat>& dB, const std::vector<Mat>& dC) {
    thread_local detail::BlockTriangularH2 solver;
    H2Result r;
    r.J = solver.solve(A11, A12, A22, B, C);
    r.spectral_abscissa = solver.spectral_abscissa();
    solver.gramians(r.Lc, r.Lo);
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
    thread_local detail::BlockTriangularH2 solver;
    H2Sensitivities s;
    s.J = solver.solve(A11, A12, A22, B, C);
    s.spectral_abscissa = solver.spectral_abscissa();
    if (!sensitivities) return s;
    solver.sensitivity(s.J_A);
    solver.input_output_sensitivities(s.J_B, s.J_C);
    return s;
}

}  // namespace flexloc::control
