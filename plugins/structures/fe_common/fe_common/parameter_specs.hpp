// ParameterSpec builders shared by the FE structure plugins' config declarations.
#pragma once

#include "flexloc/parameters.hpp"

#include <optional>
#include <string>
#include <vector>

namespace flexloc::fe::spec {

inline ParameterSpec real(std::string name, ParameterValue def, std::string unit, std::string description,
                   std::optional<double> min = {}, bool min_exclusive = false, std::optional<double> max = {}) {
    ParameterSpec s;
    s.name = std::move(name);
    s.type = ParamType::real;
    s.default_value = std::move(def);
    s.unit = std::move(unit);
    s.description = std::move(description);
    s.min = min;
    s.max = max;
    s.min_exclusive = min_exclusive;
    return s;
}
inline ParameterSpec integer(std::string name, long long def, std::string description, double min) {
    ParameterSpec s;
    s.name = std::move(name);
    s.type = ParamType::integer;
    s.default_value = def;
    s.description = std::move(description);
    s.min = min;
    return s;
}
inline ParameterSpec choice(std::string name, std::string def, std::string description, std::vector<std::string> choices) {
    ParameterSpec s;
    s.name = std::move(name);
    s.type = ParamType::string;
    s.default_value = std::move(def);
    s.description = std::move(description);
    s.choices = std::move(choices);
    return s;
}

}  // namespace flexloc::fe::spec
