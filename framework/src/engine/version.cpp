#include "flexloc/plugin.hpp"

namespace flexloc::engine {
/// The ABI tag the host expects from every plugin.
const char* host_abi_tag() { return FLEXLOC_ABI_TAG; }
}  // namespace flexloc::engine
