#include "flexloc/options.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <set>

namespace flexloc::options_detail {

namespace {

[[noreturn]] void plugin_bug(const ParameterSpec& spec, const std::string& problem) {
    throw Error(fmt::format("plugin bug: option '{}' ({}) {}", spec.name, to_string(spec.type), problem));
}

bool inside(const ParameterSpec& spec, double x) {
    if (spec.min && (spec.min_exclusive ? !(x > *spec.min) : !(x >= *spec.min))) return false;
    if (spec.max && (spec.max_exclusive ? !(x < *spec.max) : !(x <= *spec.max))) return false;
    return true;
}

std::string range(const ParameterSpec& spec) {
    std::string text;
    if (spec.min) text += fmt::format("{} {}", spec.min_exclusive ? ">" : ">=", *spec.min);
    if (spec.max) text += fmt::format("{}{} {}", text.empty() ? "" : " and ", spec.max_exclusive ? "<" : "<=", *spec.max);
    return text;
}

}  // namespace

void check_declaration(const ParameterSpec& spec, bool required) {
    const bool numeric =
        spec.type == ParamType::real || spec.type == ParamType::integer || spec.type == ParamType::real_list;
    if ((spec.min || spec.max) && !numeric) plugin_bug(spec, "has a range, but only numbers can have one");
    if (!spec.choices.empty() && spec.type != ParamType::string)
        plugin_bug(spec, "has choices, but only strings can have them");
    if (spec.min && spec.max &&
        (*spec.min > *spec.max || (*spec.min == *spec.max && (spec.min_exclusive || spec.max_exclusive))))
        plugin_bug(spec, fmt::format("has an empty range ({})", range(spec)));
    if (required) return;
    const ParameterValue& v = spec.default_value;
    if (std::holds_alternative<std::monostate>(v))
        plugin_bug(spec, spec.choices.empty() ? "has no default value"
                                              : "has a default that is none of its choices");
    if (const double* x = std::get_if<double>(&v); x && !inside(spec, *x))
        plugin_bug(spec, fmt::format("has the default {} outside its range ({})", *x, range(spec)));
    if (const long long* n = std::get_if<long long>(&v); n && !inside(spec, static_cast<double>(*n)))
        plugin_bug(spec, fmt::format("has the default {} outside its range ({})", *n, range(spec)));
    if (const auto* list = std::get_if<std::vector<double>>(&v))
        for (double x : *list)
            if (!inside(spec, x)) plugin_bug(spec, fmt::format("has the default entry {} outside its range ({})", x, range(spec)));
    if (const auto* text = std::get_if<std::string>(&v);
        text && !spec.choices.empty() && std::find(spec.choices.begin(), spec.choices.end(), *text) == spec.choices.end())
        plugin_bug(spec, fmt::format("has the default \"{}\" that is none of its choices", *text));
}

void check_unique(const std::vector<ParameterSpec>& specs) {
    std::set<std::string> seen;
    for (const ParameterSpec& spec : specs)
        if (!seen.insert(spec.name).second) plugin_bug(spec, "is declared twice");
}

}  // namespace flexloc::options_detail
