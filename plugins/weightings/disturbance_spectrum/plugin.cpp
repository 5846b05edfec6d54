#include "spectrum_weighting.hpp"

FLEXLOC_PLUGIN(flexloc::weightings::disturbance_spectrum_plugin)
