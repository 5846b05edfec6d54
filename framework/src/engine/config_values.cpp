// Value checking: a plugin section against its declared ParameterSpecs (Config::parameters).
#include "flexloc/engine/config.hpp"

#include "engine/config_internal.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <optional>

namespace flexloc::engine {

using namespace config_detail;

namespace {

// ---- describing values and expectations -----------------------------------------------------

std::string format_number(double x) { return fmt::format("{}", x); }

std::string range_text(const ParameterSpec& spec) {
    if (spec.min && spec.max)
        return fmt::format("in {}{}, {}{}", spec.min_exclusive ? "(" : "[", format_number(*spec.min),
                           format_number(*spec.max), spec.max_exclusive ? ")" : "]");
    if (spec.min) return fmt::format("{} {}", spec.min_exclusive ? ">" : ">=", format_number(*spec.min));
    if (spec.max) return fmt::format("{} {}", spec.max_exclusive ? "<" : "<=", format_number(*spec.max));
    return "";
}

// "a real number > 0 in rad/s", "one of \"a\", \"b\"", ...: the fix text of type/range errors.
std::string expectation(const ParameterSpec& spec) {
    std::string text;
    switch (spec.type) {
        case ParamType::real: text = "a real number"; break;
        case ParamType::integer: text = "an integer"; break;
        case ParamType::boolean: text = "true or false"; break;
        case ParamType::string: text = "a string"; break;
        case ParamType::real_list: text = "a list of real numbers (or a single number)"; break;
        case ParamType::transfer_function:
            text = "a transfer function: a number k or {num = [...], den = [...]} in descending powers of s";
            break;
    }
    if (spec.type == ParamType::string && !spec.choices.empty()) {
        std::vector<std::string> quoted;
        for (const auto& choice : spec.choices) quoted.push_back(fmt::format("\"{}\"", choice));
        text = "one of " + join(quoted);
    }
    const std::string range = range_text(spec);
    if (!range.empty()) text += (spec.type == ParamType::real_list ? ", each " : " ") + range;
    if (!spec.unit.empty()) text += fmt::format(" in {}", spec.unit);
    return text;
}

std::string key_help(const ParameterSpec& spec) {
    std::string text = fmt::format("{} = {}", spec.name, expectation(spec));
    if (!spec.description.empty()) text += fmt::format(" ({})", spec.description);
    return text;
}

// A number from an integer or floating-point node; nullopt for anything else.
std::optional<double> number_of(const toml::node& node) {
    if (auto v = node.as_integer()) return static_cast<double>(v->get());
    if (auto v = node.as_floating_point()) return v->get();
    return std::nullopt;
}

// Default values are declared by plugin authors; accept the obvious widenings so that
// `default_value = 3` for a real parameter does not become a plugin-bug error at read time.
ParameterValue normalized_default(const ParameterSpec& spec) {
    const ParameterValue& value = spec.default_value;
    if (spec.type == ParamType::real) {
        if (auto v = std::get_if<long long>(&value)) return static_cast<double>(*v);
    }
    if (spec.type == ParamType::real_list) {
        if (auto v = std::get_if<double>(&value)) return std::vector<double>{*v};
        if (auto v = std::get_if<long long>(&value)) return std::vector<double>{static_cast<double>(*v)};
    }
    if (spec.type == ParamType::transfer_function) {
        if (auto v = std::get_if<double>(&value)) return TransferFunction{{*v}, {1.0}};
        if (auto v = std::get_if<long long>(&value)) return TransferFunction{{static_cast<double>(*v)}, {1.0}};
    }
    return value;
}

// Validates one value against its spec. `config` is used only for error locations.
class ValueChecker {
public:
    ValueChecker(const Config& config, const ParameterSpec& spec, std::string key)
        : config_(config), spec_(spec), key_(std::move(key)) {}

    ParameterValue check(const toml::node& node) const {
        switch (spec_.type) {
            case ParamType::real: return real(node);
            case ParamType::integer: return integer(node);
            case ParamType::boolean: return boolean(node);
            case ParamType::string: return string(node);
            case ParamType::real_list: return real_list(node);
            case ParamType::transfer_function: return transfer_function(node);
        }
        return {};
    }

private:
    [[noreturn]] void fail(const std::string& problem) const {
        throw config_.error(key_, problem, fmt::format("expected {}", expectation(spec_)));
    }
    [[noreturn]] void wrong_type(const toml::node& node) const {
        fail(fmt::format("wrong type: {}", describe_node(node)));
    }

    double finite_number(const toml::node& node, const std::string& what) const {
        auto number = number_of(node);
        if (!number) {
            if (what.empty()) wrong_type(node);
            fail(fmt::format("{} is {}, not a number", what, describe_node(node)));
        }
        if (!std::isfinite(*number))
            fail(fmt::format("{} ({}) is not finite", what.empty() ? std::string("the value") : what, *number));
        return *number;
    }

    void check_range(double x, const std::string& what) const {
        const std::string subject = what.empty() ? fmt::format("{}", x) : fmt::format("{} ({})", what, x);
        if (spec_.min) {
            if (spec_.min_exclusive && !(x > *spec_.min))
                fail(fmt::format("{} is out of range: must be > {}", subject, format_number(*spec_.min)));
            if (!spec_.min_exclusive && x < *spec_.min)
                fail(fmt::format("{} is out of range: must be >= {}", subject, format_number(*spec_.min)));
        }
        if (spec_.max) {
            if (spec_.max_exclusive && !(x < *spec_.max))
                fail(fmt::format("{} is out of range: must be < {}", subject, format_number(*spec_.max)));
            if (!spec_.max_exclusive && x > *spec_.max)
                fail(fmt::format("{} is out of range: must be <= {}", subject, format_number(*spec_.max)));
        }
    }

    ParameterValue real(const toml::node& node) const {
        const double x = finite_number(node, "");
        check_range(x, "");
        return x;
    }

    ParameterValue integer(const toml::node& node) const {
        long long n = 0;
        if (auto v = node.as_integer()) {
            n = v->get();
        } else if (auto f = node.as_floating_point()) {
            // A real is accepted only when it is exactly an integer (e.g. 1e3).
            const double x = f->get();
            if (!std::isfinite(x) || std::floor(x) != x)
                fail(fmt::format("wrong type: {} is not an integer", describe_node(node)));
            constexpr double two_to_63 = 9223372036854775808.0;
            if (!(x >= -two_to_63 && x < two_to_63))
                fail(fmt::format("{} is out of range: beyond the 64-bit integer range", describe_node(node)));
            n = static_cast<long long>(x);
        } else {
            wrong_type(node);
        }
        check_integer_range(n);
        return n;
    }

    // The 64-bit value against the declared range, compared exactly (long double holds every
    // 64-bit integer; a double would round 2^53 + 1) and printed as the integer it is.
    void check_integer_range(long long n) const {
        const long double x = static_cast<long double>(n);
        if (spec_.min) {
            const long double lo = *spec_.min;
            if (spec_.min_exclusive ? !(x > lo) : x < lo)
                fail(fmt::format("{} is out of range: must be {} {}", n, spec_.min_exclusive ? ">" : ">=",
                                 format_number(*spec_.min)));
        }
        if (spec_.max) {
            const long double hi = *spec_.max;
            if (spec_.max_exclusive ? !(x < hi) : x > hi)
                fail(fmt::format("{} is out of range: must be {} {}", n, spec_.max_exclusive ? "<" : "<=",
                                 format_number(*spec_.max)));
        }
    }

    ParameterValue boolean(const toml::node& node) const {
        if (auto v = node.as_boolean()) return v->get();
        wrong_type(node);
    }

    ParameterValue string(const toml::node& node) const {
        auto v = node.as_string();
        if (!v) wrong_type(node);
        const std::string& text = v->get();
        if (!spec_.choices.empty() &&
            std::find(spec_.choices.begin(), spec_.choices.end(), text) == spec_.choices.end()) {
            const std::string suggestion = closest_match(text, spec_.choices);
            std::string problem = fmt::format("\"{}\" is not an allowed value", text);
            if (!suggestion.empty()) problem += fmt::format(" (did you mean \"{}\"?)", suggestion);
            fail(problem);
        }
        return text;
    }

    ParameterValue real_list(const toml::node& node) const {
        std::vector<double> values;
        if (number_of(node)) {
            values.push_back(finite_number(node, ""));
            check_range(values.back(), "");
            return values;
        }
        const toml::array* array = node.as_array();
        if (!array) wrong_type(node);
        for (std::size_t i = 0; i < array->size(); ++i) {
            const std::string what = fmt::format("entry {}", i + 1);
            values.push_back(finite_number(*array->get(i), what));
            check_range(values.back(), what);
        }
        return values;
    }

    std::vector<double> coefficients(const toml::node& node, const std::string& name) const {
        std::vector<double> values;
        if (number_of(node)) {
            values.push_back(finite_number(node, name));
            return values;
        }
        const toml::array* array = node.as_array();
        if (!array) fail(fmt::format("'{}' is {}, not a list of coefficients", name, describe_node(node)));
        for (std::size_t i = 0; i < array->size(); ++i)
            values.push_back(finite_number(*array->get(i), fmt::format("{} entry {}", name, i + 1)));
        if (values.empty()) fail(fmt::format("'{}' is empty", name));
        return values;
    }

    ParameterValue transfer_function(const toml::node& node) const {
        if (number_of(node)) return TransferFunction{{finite_number(node, "the gain")}, {1.0}};
        const toml::table* table = node.as_table();
        if (!table) wrong_type(node);
        for (const auto& [key, value] : *table) {
            if (key.str() != "num" && key.str() != "den")
                fail(fmt::format("unknown key '{}' in the transfer function (only num and den)", key.str()));
        }
        const toml::node* num = table->get("num");
        const toml::node* den = table->get("den");
        if (!num || !den) fail(fmt::format("the transfer function has no '{}'", num ? "den" : "num"));
        TransferFunction tf{coefficients(*num, "num"), coefficients(*den, "den")};
        if (tf.den.front() == 0.0)
            fail("the leading coefficient of 'den' is 0 (coefficients are in descending powers of s)");
        // A weight becomes a state-space block, so it must be proper: deg(num) <= deg(den).
        std::size_t leading_zeros = 0;
        while (leading_zeros + 1 < tf.num.size() && tf.num[leading_zeros] == 0.0) ++leading_zeros;
        if (tf.num.size() - leading_zeros > tf.den.size())
            fail(fmt::format("the transfer function is improper (numerator degree {} > denominator degree {})",
                             tf.num.size() - leading_zeros - 1, tf.den.size() - 1));
        return tf;
    }

    const Config& config_;
    const ParameterSpec& spec_;
    std::string key_;
};

}  // namespace

ParameterSet Config::parameters(const std::string& section, const std::vector<ParameterSpec>& specs,
                                const std::vector<std::string>& ignored_keys) const {
    ParameterSet result(section, location(section));
    const toml::node* found = node(section);
    const toml::table* table = found ? found->as_table() : nullptr;
    if (found && !table)
        throw error(section, fmt::format("must be a table, but is {}", describe_node(*found)),
                    fmt::format("write it as a {} section", section_header(section)));

    auto find_spec = [&](const std::string& name) -> const ParameterSpec* {
        for (const auto& spec : specs)
            if (spec.name == name) return &spec;
        return nullptr;
    };

    if (table) {
        for (const auto& [key_object, value] : *table) {
            const std::string name(key_object.str());
            if (std::find(ignored_keys.begin(), ignored_keys.end(), name) != ignored_keys.end()) continue;
            const std::string key = section + "." + name;
            const ParameterSpec* spec = find_spec(name);
            if (!spec) {
                std::vector<std::string> names;
                for (const auto& s : specs) names.push_back(s.name);
                const std::string suggestion = closest_match(name, names);
                std::string fix;
                if (!suggestion.empty())
                    fix = fmt::format("did you mean '{}' ({})?", suggestion, expectation(*find_spec(suggestion)));
                else if (names.empty())
                    fix = fmt::format("{} takes no keys here; remove it", section_header(section));
                else
                    fix = fmt::format("known keys of {}: {}", section_header(section), join(names));
                throw error(key, "unknown key", fix);
            }
            result.set(name, ValueChecker(*this, *spec, key).check(value), location(key));
        }
    }

    for (const auto& spec : specs) {
        if (result.has(spec.name)) continue;
        if (spec.required())
            throw error(section + "." + spec.name, "required key is missing",
                        fmt::format("add {} to {}", key_help(spec), section_header(section)));
        result.set(spec.name, normalized_default(spec));
    }
    return result;
}

ParameterSet Config::array_entry(const std::string& name, int index0, const std::vector<ParameterSpec>& specs,
                                 const std::vector<std::string>& ignored_keys) const {
    const int size = array_size(name);
    if (index0 < 0 || index0 >= size)
        throw Error(fmt::format("engine bug: entry {} of [[{}]] requested, but it has {} entries", index0 + 1, name,
                                size));
    return parameters(fmt::format("{}[{}]", name, index0 + 1), specs, ignored_keys);
}

}  // namespace flexloc::engine
