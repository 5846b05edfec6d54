// flexloc SDK: the transfer-function signal weightings of Sec. 2.5 (Fig. 2.8). The weighting
// plugins (plugins/weightings/) build on it; so do controllers that design on a plant of their
// own weights (coprime_hiramoto) and the tests of controller plugins.
#pragma once

#include "flexloc/parameters.hpp"
#include "flexloc/weighting.hpp"

#include <vector>

namespace flexloc {

/// Builds the generalized plant (2.51)-(2.60) from the first modal form and SISO weights.
/// z = [W_in u; W_er e], w = [d; n], y = -(C_m2 x + W_sn n) (eq. 2.56; docs/design.md, "Conventions").
class TransferFunctionWeighting : public Weighting {
public:
    explicit TransferFunctionWeighting(SignalWeights weights);
    GeneralizedPlant generalized_plant(const ModalPlant& plant) const override;
    SignalWeights signal_weights() const override { return weights_; }

private:
    SignalWeights weights_;
};

}  // namespace flexloc
