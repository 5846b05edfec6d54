// flexloc SDK: the transfer-function signal weightings of Sec. 2.5 (Fig. 2.8).
#pragma once

#include "flexloc/parameters.hpp"
#include "flexloc/weighting.hpp"

#include <vector>

namespace flexloc {

/// SISO weights per channel: one per disturbance (W_dist, may differ per channel, Sec. 6.1.4),
/// per sensor (W_sn), per performance output (W_er) and per control input (W_in).
struct SignalWeights {
    std::vector<TransferFunction> disturbance;  ///< n_d
    std::vector<TransferFunction> sensor_noise; ///< n_u (one per collocated sensor)
    std::vector<TransferFunction> error;        ///< n_e
    std::vector<TransferFunction> control;      ///< n_u
};

/// Builds the generalized plant (2.51)-(2.60) from the first modal form and SISO weights.
/// z = [W_in u; W_er e], w = [d; n], y = -(C_m2 x + W_sn n) (eq. 2.56; docs/design.md, "Conventions").
class TransferFunctionWeighting : public Weighting {
public:
    explicit TransferFunctionWeighting(SignalWeights weights);
    GeneralizedPlant generalized_plant(const ModalPlant& plant) const override;

private:
    SignalWeights weights_;
};

}  // namespace flexloc
