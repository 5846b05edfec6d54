// flexloc SDK: declared plugin parameters and the validated values a plugin receives.
//
// Each plugin declares its parameters (name, type, default, unit, one-line description, range).
// The host validates the plugin's config section against these declarations before the plugin is
// created: unknown keys, wrong types and out-of-range values are ConfigErrors naming file, line
// and key. A plugin therefore reads its values without checking presence or type.
#pragma once

#include "flexloc/errors.hpp"

#include <map>
#include <optional>
#include <string>
#include <variant>
#include <vector>

namespace flexloc {

/// A SISO transfer function num(s)/den(s), coefficients in descending powers of s.
/// A static gain k is {num = {k}, den = {1}}.
struct TransferFunction {
    std::vector<double> num;
    std::vector<double> den;
};

enum class ParamType { real, integer, boolean, string, real_list, transfer_function };

const char* to_string(ParamType type);

using ParameterValue =
    std::variant<std::monostate, double, long long, bool, std::string, std::vector<double>, TransferFunction>;

/// Declaration of one parameter. Plugins declare them with flexloc::Options (options.hpp),
/// bound to the members of their options struct.
struct ParameterSpec {
    std::string name;
    ParamType type = ParamType::real;
    ParameterValue default_value;  ///< std::monostate: the parameter is required
    std::string unit;              ///< "" for dimensionless
    std::string description;       ///< one line
    std::optional<double> min = {};  ///< for real/integer/real_list entries
    std::optional<double> max = {};
    bool min_exclusive = false;    ///< value must be > min rather than >= min
    std::vector<std::string> choices = {};  ///< allowed strings, empty for any
    bool max_exclusive = false;    ///< value must be < max rather than <= max

    bool required() const { return std::holds_alternative<std::monostate>(default_value); }
};

/// Validated values of one config section (or one entry of an array of tables).
class ParameterSet {
public:
    ParameterSet() = default;
    ParameterSet(std::string section, SourceLocation section_location)
        : section_(std::move(section)), section_location_(std::move(section_location)) {}

    double real(const std::string& name) const;
    long long integer(const std::string& name) const;
    /// The integer as an int, for counts and sizes. The config's value is checked as the 64-bit
    /// integer it holds; one outside the int range is a ConfigError naming the key, never a
    /// silent wrap into another, valid-looking value.
    int integer_as_int(const std::string& name) const;
    bool boolean(const std::string& name) const;
    const std::string& string(const std::string& name) const;
    const std::vector<double>& real_list(const std::string& name) const;
    const TransferFunction& transfer_function(const std::string& name) const;

    bool has(const std::string& name) const { return values_.count(name) != 0; }
    /// True when the value came from the config file (not from a default).
    bool given(const std::string& name) const { return given_.count(name) != 0; }

    /// Dotted section name, e.g. "structure" or "actuator[2]".
    const std::string& section() const { return section_; }
    /// Location of a key (or of the section when the key was not given).
    SourceLocation where(const std::string& name) const;

    /// A ConfigError about `name` with the key's location: for checks a plugin makes itself
    /// (e.g. a pair position against the beam length).
    ConfigError error(const std::string& name, const std::string& problem, const std::string& fix) const;

    void set(const std::string& name, ParameterValue value, std::optional<SourceLocation> where = {});
    const std::map<std::string, ParameterValue>& values() const { return values_; }

private:
    const ParameterValue& get(const std::string& name) const;

    std::string section_;
    SourceLocation section_location_;
    std::map<std::string, ParameterValue> values_;
    std::map<std::string, SourceLocation> given_;
};

}  // namespace flexloc
