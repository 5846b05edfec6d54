// The H2 norm squared of the SDK (flexloc/control.hpp) with its adjoint gradient: Gramians by
// Bartels-Stewart on one Schur form, refined in mixed precision (docs/numerics.md).
#include "flexloc/control.hpp"

#include "core/control_checks.hpp"
#include "core/gramian_refinement.hpp"
#include "core/schur_solvers.hpp"
#include "core/slicot.hpp"
#include "flexloc/errors.hpp"

#include <fmt/format.h>

#include <vector>

namespace flexloc::control {

using namespace detail;

using detail::balance_diagonally;
using detail::blas_product;
using detail::SchurFactor;
using detail::solve_quasi_triangular_lyapunov;

namespace {

// Derivative k of a design-variable list: an empty list, or an empty matrix in it, means zero.
const Mat* derivative_or_null(const std::vector<Mat>& derivatives, std::size_t k) {
    if (derivatives.empty() || derivatives[k].size() == 0) return nullptr;
    return &derivatives[k];
}

// Work arrays of h2_squared, kept per thread so repeated evaluations do not allocate.
struct GramianWork {
    SchurFactor factor;
    Mat B_schur, C_schur, Xc, Xo, row, product, C_Lc, Lo_Lc, Lo_B;
};

}  // namespace

H2Result h2_squared(const Mat& A, const Mat& B, const Mat& C, const std::vector<Mat>& dA, const std::vector<Mat>& dB,
                    const std::vector<Mat>& dC) {
    constexpr const char* function = "h2_squared";
    require_square(function, "A", A);
    const Eigen::Index n = A.rows(), m = B.cols(), p = C.rows();
    require_shape(function, "B", B, n, m);
    require_shape(function, "C", C, p, n);
    require_finite(function, "A", A);
    require_finite(function, "B", B);
    require_finite(function, "C", C);

    const std::size_t design_size = std::max({dA.size(), dB.size(), dC.size()});
    for (const auto* list : {&dA, &dB, &dC})
        if (!list->empty() && list->size() != design_size)
            throw Error(fmt::format("flexloc::control::h2_squared: dA, dB, dC have {}, {}, {} entries; each must be "
                                    "empty or have one per design variable",
                                    dA.size(), dB.size(), dC.size()));
    for (std::size_t k = 0; k < design_size; ++k) {
        if (const Mat* d = derivative_or_null(dA, k)) require_shape(function, "dA[k]", *d, n, n);
        if (const Mat* d = derivative_or_null(dB, k)) require_shape(function, "dB[k]", *d, n, m);
        if (const Mat* d = derivative_or_null(dC, k)) require_shape(function, "dC[k]", *d, p, n);
    }

    H2Result result;
    result.gradient = Vec::Zero(static_cast<Eigen::Index>(design_size));
    if (n == 0) {
        result.Lc.resize(0, 0);
        result.Lo.resize(0, 0);
        return result;
    }

    // One real Schur form A = U S U' serves both Gramians (thread_local: no allocation per call
    // once the sizes are known). Its eigenvalues decide stability before anything else.
    // Diagonal balancing first (LAPACK DGEBAL, JOB = 'S'): A_b = D^-1 A D with D a power-of-two
    // diagonal, so exact in floating point; B_b = D^-1 B, C_b = C D leave J unchanged and
    // L_c = D L_c,b D, L_o = D^-1 L_o,b D^-1. QR on A_b resolves eigenvalues to about
    // eps ||A_b|| instead of eps ||A||: an H-infinity closed loop with sensor noise 1e-5 has
    // ||A_c||_F ~ 4e9 from low-rank observer gains and a genuine pole at ~-5e-5, which only the
    // balanced matrix separates from the imaginary axis.
    thread_local GramianWork work;
    thread_local Mat balanced_A, balanced_B, balanced_C;
    thread_local Vec balance;
    balanced_A = A;
    balance = balance_diagonally(balanced_A);
    balanced_B = balance.cwiseInverse().asDiagonal() * B;
    balanced_C = C * balance.asDiagonal();
    work.factor.factor(balanced_A, function);
    const double abscissa = max_real_part(work.factor.wr.data(), n), margin = stability_margin(balanced_A);
    if (!(abscissa < -margin))
        throw NumericalError("closed_loop_unstable",
                             fmt::format("flexloc::control::h2_squared: A is not stable, max Re(lambda) = {:.6g} >= "
                                         "-{:.3g}",
                                         abscissa, margin));
    result.spectral_abscissa = abscissa;

    // A L_c + L_c A' + B B' = 0 (3.21) becomes S Xc + Xc S' = -(U'B)(U'B)' with L_c = U Xc U'.
    blas_product(work.factor.vectors, true, balanced_B, false, work.B_schur);
    blas_product(work.B_schur, false, work.B_schur, true, work.Xc, -1.0);
    solve_quasi_triangular_lyapunov(work.factor.schur, work.factor.blocks, work.Xc, work.row);

    // A' L_o + L_o A + C'C = 0 becomes S' Xo + Xo S = -(CU)'(CU); solved reversed (see factor()).
    blas_product(balanced_C, false, work.factor.vectors, false, work.C_schur);
    work.Xo.resize(n, n);
    work.Xo.noalias() = -work.C_schur.rowwise().reverse().transpose() * work.C_schur.rowwise().reverse();
    solve_quasi_triangular_lyapunov(work.factor.reversed_schur, work.factor.reversed_blocks, work.Xo, work.row);
    work.Xo = work.Xo.reverse().eval();
    if (!work.Xc.allFinite() || !work.Xo.allFinite())
        throw NumericalError("lyapunov_singular",
                             "flexloc::control::h2_squared: a Gramian is not finite (A nearly singular in the "
                             "Lyapunov sense)");

    // The Gramians in the (balanced) original coordinates (returned, and used by the gradient).
    blas_product(work.factor.vectors, false, work.Xc, false, work.product);
    blas_product(work.product, false, work.factor.vectors, true, result.Lc);
    symmetrize(result.Lc);
    blas_product(work.factor.vectors, false, work.Xo, false, work.product);
    blas_product(work.product, false, work.factor.vectors, true, result.Lo);
    symmetrize(result.Lo);
    // Mixed-precision refinement of both Gramians (refine_gramian), always at least one residual
    // and correction: on an H-infinity closed loop at sensor noise 1e-5 (||A_b|| / |max Re lambda|
    // ~ 1e14) the double solve was off by percents in J; refining only above a conditioning
    // threshold made J switch method inside a finite-difference stencil (plate_pzt_6_4_hinf at
    // (1.0, 0.4): 4e-5 against 7e-7 always). The loop ends early only where the full loop would
    // return the same bits (the predicted stop, gramian_refinement.hpp).
    {
        DoubleDoubleMat Qc, Qo;
        double_double_product(balanced_B, {balanced_B.transpose(), {}}, Qc);
        double_double_product(balanced_C.transpose(), {balanced_C, {}}, Qo);
        // The observability Gramian first: its first correction bounds the controllability
        // Gramian's first contraction rate from below (gramian_refinement.hpp).
        RefinementPrediction prediction;
        const RefinedGramian Lo = refine_gramian(balanced_A.transpose(), Qo, work.factor, true, result.Lo,
                                                 balance.cwiseInverse(), work.row, prediction);
        prediction.first_rate = Lo.first_rate;
        const RefinedGramian Lc =
            refine_gramian(balanced_A, Qc, work.factor, false, result.Lc, balance, work.row, prediction);
        result.J = double_double_inner(Qo, Lc.L);  // trace(C L_c C') = <C'C, L_c>
        result.Lc = Lc.L.hi;  // hi is hi + lo rounded to double (add_to_double_double renormalizes)
        result.Lo = Lo.L.hi;
    }
    if (!balance.isOnes(0.0)) {
        result.Lc = balance.asDiagonal() * result.Lc * balance.asDiagonal();
        result.Lo = balance.cwiseInverse().asDiagonal() * result.Lo * balance.cwiseInverse().asDiagonal();
    }
    if (design_size == 0) return result;

    // dJ = trace(L_o (dA L_c + L_c dA' + dB B' + B dB')) + 2 trace(dC L_c C'). With L_o, L_c
    // symmetric each trace is a Frobenius inner product with a matrix formed once:
    //   trace(L_o (dA L_c + L_c dA')) = 2 <dA, L_o L_c>,  trace(L_o (dB B' + B dB')) = 2 <dB, L_o B>,
    //   trace(dC L_c C') = <dC, C L_c>,
    // so each design variable costs O(n^2), not a matrix product.
    if (!dA.empty()) blas_product(result.Lo, false, result.Lc, false, work.Lo_Lc);
    if (!dB.empty()) blas_product(result.Lo, false, B, false, work.Lo_B);
    if (!dC.empty()) blas_product(C, false, result.Lc, false, work.C_Lc);
    for (std::size_t k = 0; k < design_size; ++k) {
        double derivative = 0.0;
        if (const Mat* d = derivative_or_null(dA, k)) derivative += d->cwiseProduct(work.Lo_Lc).sum();
        if (const Mat* d = derivative_or_null(dB, k)) derivative += d->cwiseProduct(work.Lo_B).sum();
        if (const Mat* d = derivative_or_null(dC, k)) derivative += d->cwiseProduct(work.C_Lc).sum();
        result.gradient[static_cast<Eigen::Index>(k)] = 2.0 * derivative;
    }
    return result;
}

H2Result h2_squared(const ClosedLoop& loop, const std::vector<Mat>& dA, const std::vector<Mat>& dB,
                    const std::vector<Mat>& dC) {
    if (loop.D.size() != 0) {
        require_shape("h2_squared", "D", loop.D, loop.C.rows(), loop.B.cols());
        const double feedthrough = loop.D.cwiseAbs().maxCoeff();
        if (feedthrough != 0.0)
            throw NumericalError("h2_feedthrough",
                                 fmt::format("flexloc::control::h2_squared: the closed loop has a feedthrough "
                                             "(max |D_ij| = {:.3g}); its H2 norm is infinite",
                                             feedthrough));
    }
    return h2_squared(loop.A, loop.B, loop.C, dA, dB, dC);
}

}  // namespace flexloc::control
