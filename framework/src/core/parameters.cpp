#include "flexloc/parameters.hpp"

#include <fmt/format.h>

#include <limits>

namespace flexloc {

namespace {

// Name of the type a ParameterValue alternative holds, for messages about plugin bugs.
const char* held_type_name(const ParameterValue& value) {
    switch (value.index()) {
        case 0: return "nothing";
        case 1: return to_string(ParamType::real);
        case 2: return to_string(ParamType::integer);
        case 3: return to_string(ParamType::boolean);
        case 4: return to_string(ParamType::string);
        case 5: return to_string(ParamType::real_list);
        case 6: return to_string(ParamType::transfer_function);
    }
    return "unknown";
}

std::string describe_key(const std::string& section, const std::string& name) {
    return section.empty() ? fmt::format("'{}'", name) : fmt::format("'{}' of section [{}]", name, section);
}

// A typed getter asked for the wrong alternative: this is a plugin bug (its declared spec and its
// reads disagree), so it is a plain Error rather than a ConfigError aimed at the user.
template <class T>
const T& typed(const ParameterValue& value, const std::string& section, const std::string& name,
               ParamType wanted) {
    if (const T* held = std::get_if<T>(&value)) return *held;
    throw Error(fmt::format("plugin bug: parameter {} holds a {} but was read as a {}", describe_key(section, name),
                            held_type_name(value), to_string(wanted)));
}

}  // namespace

const char* to_string(ParamType type) {
    switch (type) {
        case ParamType::real: return "real";
        case ParamType::integer: return "integer";
        case ParamType::boolean: return "boolean";
        case ParamType::string: return "string";
        case ParamType::real_list: return "real_list";
        case ParamType::transfer_function: return "transfer_function";
    }
    return "unknown";
}

const ParameterValue& ParameterSet::get(const std::string& name) const {
    auto found = values_.find(name);
    if (found == values_.end() || std::holds_alternative<std::monostate>(found->second)) {
        std::string known;
        for (const auto& [key, value] : values_) known += (known.empty() ? "" : ", ") + key;
        throw Error(fmt::format("plugin bug: parameter {} has no value (declared parameters: {})",
                                describe_key(section_, name), known.empty() ? "none" : known));
    }
    return found->second;
}

double ParameterSet::real(const std::string& name) const {
    return typed<double>(get(name), section_, name, ParamType::real);
}

long long ParameterSet::integer(const std::string& name) const {
    return typed<long long>(get(name), section_, name, ParamType::integer);
}

int ParameterSet::integer_as_int(const std::string& name) const {
    const long long value = integer(name);
    constexpr long long lowest = std::numeric_limits<int>::min(), highest = std::numeric_limits<int>::max();
    if (value < lowest || value > highest)
        throw error(name, fmt::format("{} is out of range: it does not fit in a 32-bit integer", value),
                    value > highest ? fmt::format("use a value of at most {}", highest)
                                    : fmt::format("use a value of at least {}", lowest));
    return static_cast<int>(value);
}

bool ParameterSet::boolean(const std::string& name) const {
    return typed<bool>(get(name), section_, name, ParamType::boolean);
}

const std::string& ParameterSet::string(const std::string& name) const {
    return typed<std::string>(get(name), section_, name, ParamType::string);
}

const std::vector<double>& ParameterSet::real_list(const std::string& name) const {
    return typed<std::vector<double>>(get(name), section_, name, ParamType::real_list);
}

const TransferFunction& ParameterSet::transfer_function(const std::string& name) const {
    return typed<TransferFunction>(get(name), section_, name, ParamType::transfer_function);
}

SourceLocation ParameterSet::where(const std::string& name) const {
    auto found = given_.find(name);
    return found != given_.end() ? found->second : section_location_;
}

ConfigError ParameterSet::error(const std::string& name, const std::string& problem, const std::string& fix) const {
    const std::string key = section_.empty() ? name : section_ + "." + name;
    return ConfigError(where(name), key, problem, fix);
}

void ParameterSet::set(const std::string& name, ParameterValue value, std::optional<SourceLocation> where) {
    values_[name] = std::move(value);
    // A value set without a location is a default (or computed): it was not given by the user.
    if (where)
        given_[name] = std::move(*where);
    else
        given_.erase(name);
}

}  // namespace flexloc
