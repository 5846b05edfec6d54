#include "channel_weights.hpp"

FLEXLOC_PLUGIN(flexloc::weightings::transfer_function_plugin)
