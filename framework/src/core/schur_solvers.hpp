// Internal (not SDK): real Schur factorizations and Bartels-Stewart solvers on quasi-triangular
// matrices, shared by h2_squared, LyapunovSolver and h2_squared_block_triangular.
#pragma once

#include "core/small_real_schur.hpp"
#include "flexloc/control.hpp"
#include "flexloc/types.hpp"

#include <Eigen/Eigenvalues>

#include <vector>

namespace flexloc::control::detail {

/// In place A <- D^-1 A D by the scaling of LAPACK DGEBAL (JOB = 'S': power-of-two diagonal D, so
/// exact, no permutation; a block-triangular A stays block triangular); returns D (ones, A
/// unchanged, if A has a NaN, where DGEBAL refuses). Eigenvalues (and Schur vectors) of the result
/// are resolved to ~eps ||D^-1 A D|| instead of ~eps ||A||.
Vec balance_diagonally(Mat& A);
/// The same by calling DGEBAL itself (tests compare both).
Vec lapack_balance_diagonally(Mat& A);

/// How balanced_stable_subspace computes its sorted real Schur form: DGEES with SORT = 'S', or
/// small_real_schur and then DTRSEN (the reordering DGEES itself calls); `automatic` takes the
/// latter below SchurFactor::lapack_schur_from, where small_real_schur is the cheaper QR.
enum class StableSchurMethod { automatic, lapack_dgees, small_qr_and_dtrsen };

/// Basis U (order x dimension, not orthonormal) of the stable invariant subspace of H: a real
/// Schur form with the eigenvalues Re < 0 ordered first, on H balanced by balance_diagonally (the
/// subspace Z of D^-1 H D is D Z of H); `abscissa` is the largest real part among them,
/// `balanced_norm` ||D^-1 H D||_F (the scale they are resolved at). False when the Schur form or
/// its reordering fails or does not give exactly `dimension` of them leading (DGEES's test).
bool balanced_stable_subspace(const Mat& H, Eigen::Index dimension, Mat& U, double& abscissa, double& balanced_norm,
                              StableSchurMethod method = StableSchurMethod::automatic);

/// Extended precision (x87 80-bit long double on x86-64): residuals and refinement steps of
/// badly conditioned equations (control::refine_care, h2_squared's Gramian refinement).
using LongMat = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;

/// Start of each diagonal block (1x1 real eigenvalue or 2x2 complex pair) of an upper
/// quasi-triangular S, plus a final entry n. Instantiated for Mat and LongMat.
template <class Matrix>
void quasi_triangular_blocks(const Matrix& S, std::vector<Eigen::Index>& starts);

/// Solves S X + X S' = C in place (C symmetric on entry, the symmetric X on exit) for an upper
/// quasi-triangular S with diagonal blocks `starts`. `row` is scratch. Instantiated for Mat and
/// LongMat.
template <class Matrix>
void solve_quasi_triangular_lyapunov(const Matrix& S, const std::vector<Eigen::Index>& starts, Matrix& X, Matrix& row);

/// S X + X S' = C as solve_quasi_triangular_lyapunov (double), for many C with one S: the 1x1..4x4
/// Kronecker systems of all pairs of diagonal blocks are eliminated once in factor(), and solve()
/// runs the block equations in loops over contiguous columns (X is symmetric: row k of the solved
/// trailing block is its column k; the sum over the blocks right of l is applied right-looking,
/// along column l of S) instead of Eigen's products of 1- and 2-row blocks. The same equations,
/// rounded in another order (not bit-identical to solve_quasi_triangular_lyapunov); about a third
/// of its instructions at 21 states. For care_simplified_newton's chord steps (~10 per Schur form).
class QuasiTriangularLyapunovSolver {
public:
    /// One eliminated Kronecker system (I (x) S_kk + S_ll (x) I, size s q): multipliers below the
    /// diagonal, U on and above it, pivot[c] the row swapped with c.
    struct Kronecker {
        double lu[4][4];
        int pivot[4];
        int size;
    };
    /// S upper quasi-triangular with diagonal blocks `starts`; both are referenced, not copied.
    void factor(const Mat& S, const std::vector<Eigen::Index>& starts);
    // S and starts are referenced: a temporary would dangle.
    void factor(Mat&&, const std::vector<Eigen::Index>&) = delete;
    void factor(const Mat&, std::vector<Eigen::Index>&&) = delete;
    /// C symmetric on entry, the symmetric X on exit. `work` is scratch.
    void solve(Mat& X, Mat& work) const;

private:
    const Mat* S_ = nullptr;
    const std::vector<Eigen::Index>* starts_ = nullptr;
    std::vector<Kronecker> kronecker_;  // pair (k, l), l >= k, at k * blocks + l
};

/// row(0..s, l0 .. l0 + q) -= row(0..s, l0 + q ..) S(l0 .. l0 + q, l0 + q ..)' (`row` 2 x n, the
/// block row of solve_quasi_triangular_lyapunov; s, q <= 2): the update of one Kronecker block by
/// the solved blocks to its right. Each entry's sum is taken in the order of its terms from the
/// first, as Eigen's lazy (coefficient-based) product formed it before, so the bits are the same
/// (test_schur_solvers.cpp); its s x q sums advance side by side over the adjacent entries of
/// `row` and of S's two rows. Why: through Eigen these updates read a row of `row` and a row of S
/// with strides, ~10 instructions per multiply-add, 28 % of the solver's instructions on the
/// 40-state beam loop of coprime_hiramoto. Instantiated for Mat and LongMat.
template <class Matrix>
void subtract_row_products(Matrix& row, Eigen::Index s, const Matrix& S, Eigen::Index l0, Eigen::Index q);

/// Eigenvalues wr + i wi of an upper quasi-triangular S with diagonal blocks `starts`, read off
/// its 1x1 and 2x2 blocks. Instantiated for Mat and LongMat.
template <class Matrix, class Vector>
void quasi_triangular_eigenvalues(const Matrix& S, const std::vector<Eigen::Index>& starts, Vector& wr, Vector& wi);

/// Solves P X + X Q' = C in place (C on entry, X on exit; P m x m and Q n x n upper
/// quasi-triangular with diagonal blocks `p_starts`, `q_starts`). `row` is scratch.
void solve_quasi_triangular_sylvester(const Mat& P, const std::vector<Eigen::Index>& p_starts, const Mat& Q,
                                      const std::vector<Eigen::Index>& q_starts, Mat& X, Mat& row);

/// LAPACK DTRSYL3 (level-3 blocked Bartels-Stewart) on upper quasi-triangular P (m x m), Q (n x n):
/// P X + X Q' = C, or with `transposed` P' X + X Q = C, in place (C on entry, X on exit). DTRSYL3's
/// overflow guard SCALE < 1 is divided out (a non-finite X is left for the callers' finiteness
/// checks, as with the hand-written solvers). Returns false, X = C restored from `backup`, when
/// DTRSYL3 had to perturb near-singular diagonal blocks (INFO = 1): the caller then solves by hand.
bool lapack_quasi_triangular_sylvester(const Mat& P, const Mat& Q, bool transposed, Mat& X, Mat& backup);

/// C = alpha op(A) op(B) + beta C by BLAS DGEMM, op(X) = X' where `transpose_*` says so; C is
/// resized when beta = 0 and must not alias A or B. OpenBLAS picks FMA kernels for the CPU at load
/// time, while Eigen's own products run on SSE2 in this portable build: at 40 .. 202 states DGEMM
/// takes a half to a fifth of Eigen's time (docs/performance.md, "The Gramian refinement's cost").
void blas_product(const Mat& A, bool transpose_A, const Mat& B, bool transpose_B, Mat& C, double alpha = 1.0,
                  double beta = 0.0);

/// The same for blocks, op = 'N' or 'T': A, B may be blocks or expressions (Ref evaluates an
/// expression into a temporary); C, a matrix or a block, must have its shape already and must
/// not alias A or B. For the observer loop's gradient products (h2_block_triangular.cpp), 21 x 21
/// x 16 on beam_modal 10 modes / 16 pairs, where Eigen's SSE2 GEMM spends more on packing.
void blas_block_product(Eigen::Ref<const Mat> A, char op_A, Eigen::Ref<const Mat> B, char op_B, Eigen::Ref<Mat> C,
                        double alpha = 1.0, double beta = 0.0);

using CMat = Eigen::MatrixXcd;
/// C = alpha op(A) op(B) + beta C for complex matrices by BLAS ZGEMM, op = 'N', 'T' or 'C' (the
/// adjoint). A, B may be blocks or expressions (Ref evaluates an expression into a temporary); C,
/// a matrix or a block, must have its shape already and must not alias A or B. Why: the eigen
/// path's products (h2_eigen.cpp) were ~40 % of beam_modal's time in Eigen's SSE2 complex GEMM,
/// whose packing of the large factor alone was 13 % (perf, docs/performance.md "Issue 13,
/// session 10"); OpenBLAS's ZGEMM runs its FMA kernels.
void blas_product(Eigen::Ref<const CMat> A, char op_A, Eigen::Ref<const CMat> B, char op_B, Eigen::Ref<CMat> C,
                  std::complex<double> alpha = 1.0, std::complex<double> beta = 0.0);

struct SchurFactor;
/// P X + X Q' = C (`transposed`: P' X + X Q = C) on the Schur forms of two factorizations, in place.
/// LAPACK DTRSYL3 when both have at least `SchurFactor::lapack_sylvester_from` states, else
/// solve_quasi_triangular_sylvester (transposed: on the reversed forms). `row`, `scratch`: work.
void solve_sylvester(const SchurFactor& p, const SchurFactor& q, Mat& X, bool transposed, Mat& row, Mat& scratch);

/// A = U S U' with what the quasi-triangular solvers need: below `lapack_schur_from` states the
/// hand-written small_real_schur (core/small_real_schur.hpp: DLAHQR's double-shift QR with its
/// reflectors applied inline; 0.55-0.6x the instructions of Eigen's RealSchur at 21-74 states,
/// which it replaced in branch `qr`), LAPACK DGEES from there (blocked Hessenberg reduction,
/// multishift QR with aggressive early deflation; docs/performance.md, "Issue 13, session 11").
/// Both give complex pairs as 2x2 blocks in the standard form of DLANV2.
struct SchurFactor {
    /// DGEES from here. On the modal closed loops of bench_control the hand-written form takes
    /// less CPU time up to ~150 states (BM_SmallRealSchur against DGEES: 620 / 966 us at 75,
    /// 1.35 / 2.16 ms at 100, 4.1 / 4.6 ms at 150, 9.3 / 8.3 ms at 200), but with the switch at
    /// 150 plate_6_2 hinf_exact took 1.06x the time (branch `qr`, docs/performance.md): kept at 75.
    static constexpr Eigen::Index lapack_schur_from = 75;
    /// DTRSYL3 instead of solve_quasi_triangular_sylvester for m, n >= this (bench_control
    /// BM_QuasiTriangularSylvester: equal at 126 and 150 states, 0.85x the time at 201, 0.6x at 402;
    /// docs/performance.md, branch `trsyl3`). Lyapunov equations stay hand-written: DTRSYL3 does not
    /// use their symmetry and took 1.7x the time at 201 states, 1.2x at 402.
    static constexpr Eigen::Index lapack_sylvester_from = 150;
    SmallSchurWork small_schur_work;  // reused: keeps its storage between factorizations
    std::vector<double> lapack_work;
    Mat schur, vectors, reversed_schur;
    Vec wr, wi;  // eigenvalues, read off the diagonal blocks
    std::vector<Eigen::Index> blocks, reversed_blocks;

    /// Throws NumericalError("lyapunov_schur_failed") naming `function` when the QR algorithm fails.
    /// S' X + X S = C is S~ Z + Z S~' = P C P with S~ = P S' P (P the reversal, `reversed_schur`),
    /// again upper quasi-triangular: one solver serves both kinds of equation.
    void factor(const Mat& A, const char* function);
    /// max Re(lambda); -infinity for an empty A.
    double spectral_abscissa() const;
    /// In Schur coordinates: S Y + Y S' = C (`transposed`: S' Y + Y S = C, on the reversed form),
    /// C symmetric on entry, Y on exit. `row` is scratch.
    void solve_lyapunov(Mat& Y, bool transposed, Mat& row) const;
};

/// The factorization behind a LyapunovSolver: for Balancing::diagonal, `balance` is D and
/// `schur` the form of `balanced` = D^-1 A D (D = ones otherwise, `balanced` = A). What
/// BlockTriangularH2 takes instead of factoring the same block again.
struct LyapunovSolverAccess {
    static const SchurFactor& schur(const LyapunovSolver& s);
    static const Vec& balance(const LyapunovSolver& s);
    static const Mat& balanced(const LyapunovSolver& s);
};

}  // namespace flexloc::control::detail
