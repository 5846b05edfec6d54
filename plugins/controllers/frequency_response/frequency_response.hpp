// Frequency responses of a generalized plant's parts that no controller can change, with
// derivatives: the optimistic closed loop P11 - P12 P12^+ P11 P21^+ P21 (MNRD, Sec. 4.1.4-4.1.5)
// and its full-information and full-control parts (the H-infinity ARE thresholds), their peak
// singular value over frequency. Shared by the mnrd and hinf_common controllers (not a plugin).
#pragma once

#include "flexloc/plant.hpp"
#include "flexloc/types.hpp"

#include <Eigen/Dense>

#include <utility>
#include <vector>

namespace flexloc::frequency_response {

using CMat = Eigen::MatrixXcd;

/// Which part of w -> z a response is:
/// - `optimistic`: T_zw = P11 - P12 P12^+ P11 P21^+ P21 (MNRD, (4.57));
/// - `full_information`: (I - P12 P12^+) P11. The X-ARE (4.23) Hamiltonian has an eigenvalue jw
///   exactly when gamma is a singular value of it at w (its Popov function
///   [P12*P12, P12*P11; P11*P12, P11*P11 - gamma^2 I] is singular there; Schur complement on the
///   first block, D12'C1 = 0), so its peak is the gamma where the X-ARE loses its stabilizing solution;
/// - `full_control`: P11 (I - P21^+ P21), the same for the Y-ARE (4.24) (the dual problem).
enum class Part { optimistic, full_information, full_control };

/// T(jw) of the generalized plant's part and, when `derivatives`, its derivatives with respect to
/// the design variables x_k. The plant must be stable: a pole with Re >= 0 is
/// NumericalError("mnrd_unstable_plant").
class PlantResponse {
public:
    PlantResponse(const GeneralizedPlant& plant, bool derivatives, Part part = Part::optimistic);

    /// T(jw) at one frequency with the factors that a contracted derivative needs (`contract`).
    /// Reuse one Point for many frequencies: once its matrices have their sizes, `evaluate` and
    /// `contract` allocate nothing.
    class Point {
    public:
        const CMat& T() const { return T_; }

    private:
        friend class PlantResponse;
        Eigen::VectorXcd D_;          // d_i = 1 / (jw - lambda_i)
        Vec u_, v_, u2_, v2_, re_, im_;  // the real pair forms of d and of d^2 (see Kr_), Kr u, Kr v (or Lr u, Lr v)
        CMat P_;                      // [P11 P12; P21 P22] (P22 without D22: not used)
        CMat Q12_, R12_, Pi12_, pinv12_;  // P12 = Q12 R12, Pi12 = P12 P12^+ = Q12 Q12*, P12^+ = R12^-1 Q12*
        CMat Q21_, R21_, Pi21_, pinv21_;  // the same for P21*: Pi21 = P21^+ P21
        CMat M_, T_;                  // M = P11 Pi21
        CMat PW_, X_, S_, Wb_;        // contract's workspace
    };
    /// T(jw) into `point`.
    void evaluate(double w, Point& point) const;
    /// g_k = Re tr(W* dT/dx_k) at the frequency of the last `evaluate(w, point)`, for every design
    /// variable k, W of T's size (2 T for the H2 integrand, u v* for a singular value), without
    /// forming dT_k: W is pushed back through the projectors once (reverse mode) to a weight Wb on
    /// P = [P11 P12; P21 .], and all vec dP_k come from two real matrix-vector products (dA by
    /// partial fractions, see Kr_ and L2r_), so per k only an inner product of Wb with dP_k remains.
    /// Needs `derivatives`.
    void contract(Point& point, const CMat& W, Eigen::Ref<Vec> g) const;
    /// T(jw); dT filled with one matrix per design variable when derivatives were requested
    /// (forward mode, Sec. 5.11: the full matrices; `contract` is the fast way to their inner products).
    CMat at(double w, std::vector<CMat>* dT) const;
    /// Frequencies (|Im lambda|) and half-widths (|Re lambda|) of the lightly damped poles of A.
    const std::vector<std::pair<double, double>>& resonances() const { return resonances_; }
    /// |lambda| of the real poles (corner frequencies of the weights).
    const std::vector<double>& corners() const { return corners_; }
    int design_size() const { return nd_; }

private:
    int nd_ = 0, nw_ = 0, nu_ = 0, ne_ = 0, ny_ = 0;
    Part part_ = Part::optimistic;
    bool x_side_ = true, y_side_ = true;  // Pi12 (false: I), Pi21 (false: I) in T = P11 - Pi12 P11 Pi21
    Eigen::VectorXcd lambda_;  // eigenvalues of A = V diag(lambda) V^-1
    // P(jw) = [C1; C2] (jw I - A)^-1 [B1 B2] + [D11 D12; D21 0] = sum_i d_i c_i g_i^T + D with
    // d_i = 1 / (jw - lambda_i), c_i the columns of CV = [C1; C2] V and g_i^T the rows of
    // G = V^-1 [B1 B2]: vec P = K d + vec D, K's column i = vec(c_i g_i^T). A is real, so the
    // columns of a conjugate pair are conjugate: K_i d_i + conj(K_i) d_j = a (x + x') - b (y - y')
    // + j [a (y + y') + b (x - x')] (K_i = a + j b, d_i = x + j y, d_j = x' + j y'): two real
    // matrix-vector products with Kr = [Re K_t | Im K_t] over the terms t (a pair or a real pole).
    std::vector<std::pair<int, int>> terms_;  // eigenvalue index (Im >= 0) and its conjugate's (-1: real)
    CMat CV_, G_;
    Mat Kr_;
    Eigen::VectorXcd Dvec_;
    // The same for the derivatives: vec dP_k = L_k d + vec dD_k + (the dA term, second order in d),
    // L_k's column i = vec(dc_i g_i^T + c_i dg_i^T); Lr = [Lr_1; ...; Lr_nd] stacked, dDvec likewise.
    // With dA: by partial fractions a part of Lr, the d_i^2 terms in L2r (same real pair form) and
    // the d_i d_j terms of nearly equal eigenvalues in close_ (see the constructor).
    Mat Lr_, L2r_;
    Eigen::VectorXcd dDvec_;
    struct CloseTerm {
        int k, i, j;
        Eigen::VectorXcd coefficient;  // E_k,ij vec(c_i g_j^T)
    };
    std::vector<CloseTerm> close_;
    // The forward-mode `at` (which peak's values and singular_value_at use, keeping hinf_common's
    // numerics bit for bit): C V, V^-1 B, D per block; a derivative that is exactly zero is an empty matrix.
    CMat C1V_, C2V_, G1_, G2_, D11_, D12_, D21_;
    std::vector<CMat> dC1V_, dC2V_, E_, dG1_, dG2_, dD11_, dD12_, dD21_;  // E_k = V^-1 dA V
    bool any_E_ = false;
    std::vector<std::pair<double, double>> resonances_;
    std::vector<double> corners_;
};

/// A value computed from a response (a peak, a singular value, an integral) with its gradient.
struct Value {
    double value = 0.0;
    Vec gradient;
    double frequency = 0.0;  ///< peak frequency [rad/s]
    int evaluations = 0;
};

/// The log grid of the peak search.
struct PeakGrid {
    double w_min = 0.1;     ///< [rad/s] grid start
    double w_max = 1e4;     ///< [rad/s] grid end
    int grid_points = 500;  ///< log-spaced points between w_min and w_max (plus resonances)
};

/// (4.58): sup_w sigma_max(T(jw)) sampled on the log grid, at every resonance +- 1, 2, 4
/// half-widths and every real pole; each sampled local maximum within 0.7 of the best is refined
/// by Brent's method between its neighbours (tolerance relative to the peak's width); gradient
/// Re(u* dT v) at the peak. The grid is sampled by `PlantResponse::evaluate` (it only locates the
/// maxima); the located maxima, the refinement and so the value are the forward-mode `at`'s.
Value peak(const PlantResponse& T, const PeakGrid& grid, bool gradient);
/// sigma_max(T(jw)) at one frequency (w = 0 allowed), with Re(u* dT v) when `gradient`.
Value singular_value_at(const PlantResponse& T, double w, bool gradient);

}  // namespace flexloc::frequency_response
