// The mixed-precision Gramian refinement of control::h2_squared (gramian_refinement.hpp); the
// measurements behind its stop rules are in docs/numerics.md.
#include "core/gramian_refinement.hpp"

#include "core/control_checks.hpp"
#include "core/sparse_double_double.hpp"

#include <algorithm>
#include <utility>

namespace flexloc::control::detail {

namespace {

// ||diag(d) X diag(d)||_F: the size of X in the original (unbalanced) coordinates.
double original_norm(const Mat& X, const Vec& d) { return (d.asDiagonal() * X * d.asDiagonal()).norm(); }

}  // namespace

RefinedGramian refine_gramian(const Mat& M, const DoubleDoubleMat& Q, const SchurFactor& factor, bool transposed,
                              const Mat& first, const Vec& scale, Mat& row, const RefinementPrediction& prediction) {
    constexpr int max_steps = 4;
    RefinedGramian result;
    DoubleDoubleMat& L = result.L;
    L.hi = first;
    // Work arrays, kept per thread (h2_squared runs this twice per evaluation).
    thread_local DoubleDoubleMat product, next;
    thread_local Mat R, next_R, E, half, lo_product;
    // A closed loop with many exact zeros (a modal plant, thin couplings) takes the product by its
    // nonzeros; both ways give the same Dot2 bits (sparse_double_double.hpp; only M X.lo, eps^2
    // of the product, may round once differently when the BLAS splits its sum), so the switch is
    // free. That product needs L exactly symmetric (h2_squared's is; the corrections are
    // symmetrized, so every later L is too) and finite (leaving out M(i, k) = 0 would drop the NaN
    // of 0 x Inf).
    thread_local SparseRows sparse_M;
    bool sparse = prediction.sparse_product && first.allFinite() &&
                  (first.array() == first.transpose().array()).all();
    if (sparse) {
        sparse_rows(M, sparse_M);
        sparse = sparse_M.density() <= sparse_product_density;
    }
    // L symmetric: M L + L M' = (M L) + (M L)', one compensated product per residual.
    const auto residual = [&](const DoubleDoubleMat& X, Mat& out) {
        if (sparse)  // the transposed product: symmetric_residual takes either
            transposed_double_double_product_symmetric(sparse_M, X, M, product, lo_product);
        else
            double_double_product(M, X, product);
        symmetric_residual(product, Q, out);
        ++result.residuals;
        return out.norm();
    };
    double norm = residual(L, R);
    double last_original = 0.0, last_balanced = 0.0;  // the sizes of the last correction kept
    for (int step = 0; step < max_steps && norm > 0.0; ++step) {
        // M E + E M' = -R: E = U Y U' with S Y + Y S' = -U' R U (transposed: S' Y + Y S).
        blas_product(factor.vectors, true, R, false, half);
        blas_product(half, false, factor.vectors, false, E, -1.0);
        factor.solve_lyapunov(E, transposed, row);
        blas_product(factor.vectors, false, E, false, half);
        blas_product(half, false, factor.vectors, true, E);
        symmetrize(E);
        if (!E.allFinite()) break;
        // Below double precision of L in the original (unbalanced) coordinates: no further step.
        const double original = original_norm(E, scale), original_L = original_norm(L.hi, scale);
        const double balanced = E.norm();
        if (step == 0) result.first_rate = std::max(original / original_L, balanced / L.hi.norm());
        if (original <= 0x1p-53 * original_L) break;
        next = L;
        add_to_double_double(next, E);
        // Each step shrinks the error by the solver's relative error on its right-hand side: after
        // the first correction estimated by its size relative to L (or `prediction.first_rate`,
        // the larger), after later ones measured as the ratio of the last two corrections (in
        // both coordinates, the larger). When the next correction predicted from that is far
        // below double precision of L, the full loop would form the next residual only to find
        // that correction below double precision and stop with this L: skip that residual and
        // its solve (half the refinement on a well-conditioned loop).
        const double rate = step == 0 ? std::max(result.first_rate, prediction.first_rate)
                                      : std::max(original / last_original, balanced / last_balanced);
        if (prediction.stop && rate * original <= 0x1p-53 * predicted_stop_margin * original_L) {
            std::swap(L, next);
            ++result.corrections;
            result.predicted_stop = true;
            break;
        }
        const double next_norm = residual(next, next_R);
        if (!(next_norm < 0.5 * norm)) break;
        std::swap(L, next);
        std::swap(R, next_R);
        norm = next_norm;
        last_original = original;
        last_balanced = balanced;
        ++result.corrections;
    }
    return result;
}

}  // namespace flexloc::control::detail
