// Boundary conditions shared by the FE structures: a beam end or a plate edge is simply supported,
// clamped or free; the config names them the same way in both plugins.
#pragma once

#include "fe_common/parameter_specs.hpp"

#include <string>

namespace flexloc::fe {

enum class Support { free, simply_supported, clamped };

namespace spec {
/// A `simply_supported` / `clamped` / `free` key, default simply supported.
inline ParameterSpec support(std::string name, std::string description) {
    return choice(std::move(name), "simply_supported", std::move(description), {"simply_supported", "clamped", "free"});
}
}  // namespace spec

/// The value of a key declared by spec::support (validated against its choices already).
inline Support support_from(const std::string& s) {
    if (s == "clamped") return Support::clamped;
    if (s == "free") return Support::free;
    return Support::simply_supported;
}

}  // namespace flexloc::fe
