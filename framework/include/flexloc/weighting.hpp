// flexloc SDK: signal weightings (Sec. 2.5): build the generalized plant from the modal plant.
#pragma once

#include "flexloc/plant.hpp"
#include "flexloc/structure.hpp"

namespace flexloc {

class Weighting {
public:
    virtual ~Weighting() = default;
    /// The weighted generalized plant (2.51)-(2.60), not yet block-diagonalized, with derivatives.
    virtual GeneralizedPlant generalized_plant(const ModalPlant& plant) const = 0;
};

}  // namespace flexloc
