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

/// T(jw) of the generalized plant's part and, when `derivatives`, dT/dx_k. The plant must be
/// stable: a pole with Re >= 0 is NumericalError("mnrd_unstable_plant").
class PlantResponse {
public:
    PlantResponse(const GeneralizedPlant& plant, bool derivatives, Part part = Part::optimistic);
    /// T(jw); dT filled with one matrix per design variable when derivatives were requested.
    CMat at(double w, std::vector<CMat>* dT) const;
    /// Frequencies (|Im lambda|) and half-widths (|Re lambda|) of the lightly damped poles of A.
    const std::vector<std::pair<double, double>>& resonances() const { return resonances_; }
    /// |lambda| of the real poles (corner frequencies of the weights).
    const std::vector<double>& corners() const { return corners_; }
    int design_size() const { return nd_; }

private:
    int nd_ = 0;
    Part part_ = Part::optimistic;
    Eigen::VectorXcd lambda_;  // eigenvalues of A = V diag(lambda) V^-1
    CMat C1V_, C2V_, G1_, G2_; // C V and V^-1 B: T needs O(n m) work per frequency
    CMat D11_, D12_, D21_;
    std::vector<CMat> dC1V_, dC2V_, E_, dG1_, dG2_, dD11_, dD12_, dD21_;  // E_k = V^-1 dA V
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
/// Re(u* dT v) at the peak.
Value peak(const PlantResponse& T, const PeakGrid& grid, bool gradient);
/// sigma_max(T(jw)) at one frequency (w = 0 allowed), with Re(u* dT v) when `gradient`.
Value singular_value_at(const PlantResponse& T, double w, bool gradient);

}  // namespace flexloc::frequency_response
