// --set assignments (Config::apply_override) and the value lists of `study --vary`.
#include "flexloc/engine/config.hpp"

#include "engine/config_internal.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <optional>

namespace flexloc::engine {

using namespace config_detail;

namespace {

// `name.coordinate` with no index, where `name` is no section of a run configuration: a design
// variable such as pair1.x (its names come from the structure plugin; load_case checks them).
bool names_design_variable(const std::vector<PathSegment>& segments, const toml::table& root) {
    if (segments.size() != 2 || segments[0].index || segments[1].index) return false;
    const std::string& first = segments[0].key;
    auto listed = [&](const std::vector<std::string>& list) {
        return std::find(list.begin(), list.end(), first) != list.end();
    };
    return !listed(kTables) && !listed(kArrays) && !root.contains(first);
}

std::string trim(const std::string& text) {
    std::size_t begin = 0, end = text.size();
    while (begin < end && std::isspace(static_cast<unsigned char>(text[begin]))) ++begin;
    while (end > begin && std::isspace(static_cast<unsigned char>(text[end - 1]))) --end;
    return text.substr(begin, end - begin);
}

}  // namespace

// ---- value lists ------------------------------------------------------------------------------

std::vector<std::string> split_value_list(const std::string& list, const std::string& origin) {
    auto bad = [&](const std::string& problem) {
        return ConfigError(SourceLocation{origin, 0, 0}, "--vary", problem,
                           "separate the values by commas, e.g. controller.alpha=0.015,0.02 or "
                           "disturbance[1].weight={num = [10], den = [0.01, 1]},{num = [10], den = [0.02, 1]}; "
                           "quote a string that contains a comma");
    };
    std::vector<std::string> values;
    std::string current, closers;  // closers: the brackets/braces still open, innermost last
    char quote = 0;
    for (std::size_t i = 0; i < list.size(); ++i) {
        const char c = list[i];
        current += c;
        if (quote) {
            if (c == '\\' && quote == '"' && i + 1 < list.size()) current += list[++i];  // escape in "..."
            else if (c == quote) quote = 0;
            continue;
        }
        if (c == '"' || c == '\'') quote = c;
        else if (c == '[') closers += ']';
        else if (c == '{') closers += '}';
        else if (c == ']' || c == '}') {
            if (closers.empty() || closers.back() != c)
                throw bad(fmt::format("unexpected '{}' at position {} of the value list", c, i + 1));
            closers.pop_back();
        } else if (c == ',' && closers.empty()) {
            current.pop_back();
            values.push_back(trim(current));
            current.clear();
        }
    }
    if (quote) throw bad(fmt::format("the quote {} is not closed", quote));
    if (!closers.empty()) throw bad(fmt::format("'{}' is missing at the end of the value list", closers.back()));
    values.push_back(trim(current));
    for (std::size_t k = 0; k < values.size(); ++k)
        if (values[k].empty()) throw bad(fmt::format("value {} of the list is empty", k + 1));
    return values;
}

// ---- overrides ---------------------------------------------------------------------------------

void Config::apply_override(const std::string& assignment) {
    const std::string example = "write --set section.key=value, e.g. --set controller.alpha=30 or "
                                "--set actuator[2].position=0.3";
    auto bad = [&](const std::string& problem, const std::string& fix) {
        return ConfigError(SourceLocation{"--set " + assignment, 0, 0}, "--set", problem, fix);
    };
    const std::size_t equals = assignment.find('=');
    if (equals == std::string::npos) throw bad(fmt::format("'{}' has no '='", assignment), example);
    const std::string key_text = trim(assignment.substr(0, equals));
    const std::string value_text = trim(assignment.substr(equals + 1));
    std::string path_problem;
    auto segments = parse_path(key_text, &path_problem);
    if (!segments)
        throw bad(fmt::format("'{}' is not a valid key: {}", key_text, path_problem),
                  "keys are dotted names of letters, digits, '_' and '-', array entries numbered from 1, "
                  "e.g. actuator[2].position");
    if (value_text.empty()) throw bad(fmt::format("no value after '{}='", key_text), example);

    // The value as TOML; text that does not parse is a bare string, unless it was clearly meant as
    // structured TOML (quoted, a list or a table), where the parser's complaint is more useful.
    toml::table parsed;
    bool is_toml = false;
    try {
        parsed = toml::parse(std::string_view("value = " + value_text), std::string_view("--set"));
        is_toml = parsed.size() == 1 && parsed.contains("value");
    } catch (const toml::parse_error& e) {
        const char first = value_text.front();
        if (first == '[' || first == '{' || first == '"' || first == '\'')
            throw bad(fmt::format("cannot parse the value '{}': {}", value_text, e.description()),
                      "write lists as [0.1, 0.2], tables as {num = [10], den = [0.03, 1]} and close every quote");
    }
    if (!is_toml) {
        if (value_text.find('\n') != std::string::npos)
            throw bad("the value spans several lines", "give one TOML value per --set");
        parsed = toml::table{};
        parsed.insert("value", value_text);
    }
    const toml::node& value = *parsed.get("value");
    if (names_design_variable(*segments, root_)) {
        // pair1.x = 0.3: the start of a design variable, one name for it everywhere (--grid, --x).
        const std::optional<double> start = value.value<double>();
        if (!start || !(value.is_integer() || value.is_floating_point()))
            throw bad(fmt::format("'{}' names a design variable, whose start must be a number, not {}", key_text,
                                  describe_node(value)),
                      fmt::format("e.g. --set {}=0.3", key_text));
        design_starts_[key_text] = DesignStart{*start, assignment};
        overrides_[key_text] = assignment;
        return;
    }
    // Where the replaced value was in the file, so resolved_toml() can keep it in place.
    const int previous_line = node(canonical_path(*segments)) ? location(canonical_path(*segments)).line : 0;

    // Walk to the parent table, creating tables (and appending array entries) as needed. The first
    // node created is remembered so that a failing assignment leaves the configuration untouched
    // (working on a copy instead would lose the source positions toml++ keeps per node).
    toml::table* created_in_table = nullptr;
    std::string created_key;
    toml::array* appended_to = nullptr;
    auto note_table_creation = [&](toml::table* parent, const std::string& key) {
        if (!created_in_table && !appended_to) created_in_table = parent, created_key = key;
    };
    auto note_append = [&](toml::array* array) {
        if (!created_in_table && !appended_to) appended_to = array;
    };
    try {
        toml::table* current = &root_;
        for (std::size_t k = 0; k < segments->size(); ++k) {
            const PathSegment& segment = (*segments)[k];
            const bool last = k + 1 == segments->size();
            const std::string here = canonical_path(*segments, k + 1);
            if (!segment.index) {
                if (last) {
                    current->insert_or_assign(segment.key, value);
                    break;
                }
                toml::node* next = current->get(segment.key);
                if (!next) {
                    note_table_creation(current, segment.key);
                    next = &current->insert_or_assign(segment.key, toml::table{}).first->second;
                }
                if (!next->is_table())
                    throw bad(fmt::format("'{}' is {}, not a table, so it has no key '{}'", here,
                                          describe_node(*next), (*segments)[k + 1].key),
                              fmt::format("set '{}' itself, e.g. --set {}=<value>", here, here));
                current = next->as_table();
                continue;
            }
            // An indexed segment: an entry of an array of tables ([[actuator]] sections) or of a
            // list inside a value (disturbance[1].weight.den[1]).
            toml::node* existing = current->get(segment.key);
            if (!existing) {
                note_table_creation(current, segment.key);
                existing = &current->insert_or_assign(segment.key, toml::array{}).first->second;
            }
            toml::array* array = existing->as_array();
            const std::string array_key = canonical_path(*segments, k) + (k ? "." : "") + segment.key;
            if (!array)
                throw bad(fmt::format("'{}' is {}, not an array, so it has no entry {}", array_key,
                                      describe_node(*existing), segment.index),
                          "use [n] only for [[...]] sections such as actuator[2].position or for lists such as "
                          "disturbance[1].weight.den[1]");
            const int size = static_cast<int>(array->size());
            if (segment.index > size + 1)
                throw bad(fmt::format("'{}' has {} entries, so entry {} does not exist", array_key, size,
                                      segment.index),
                          fmt::format("use an entry number from 1 to {} (or {} to add one)", size, size + 1));
            if (last) {
                if (segment.index == size + 1)
                    array->push_back(value);
                else
                    array->replace(array->cbegin() + (segment.index - 1), value);
                break;
            }
            if (segment.index == size + 1) {
                if (!array->empty() && !array->is_array_of_tables())
                    throw bad(fmt::format("'{}' is a list of values, so a new entry {} cannot hold the key '{}'",
                                          array_key, segment.index, (*segments)[k + 1].key),
                              fmt::format("set the entry itself, e.g. --set {}[{}]=<value>", array_key, segment.index));
                note_append(array);
                array->push_back(toml::table{});
            }
            toml::node* entry = array->get(static_cast<std::size_t>(segment.index - 1));
            if (!entry->is_table())
                throw bad(fmt::format("'{}' is {}, not a table, so it has no key '{}'", here, describe_node(*entry),
                                      (*segments)[k + 1].key),
                          fmt::format("set '{}' itself, e.g. --set {}=<value>", here, here));
            current = entry->as_table();
        }
    } catch (...) {
        if (created_in_table) created_in_table->erase(created_key);
        if (appended_to) appended_to->pop_back();
        throw;
    }

    const std::string key = canonical_path(*segments);
    if (previous_line > 0 && !override_original_lines_.count(key)) override_original_lines_[key] = previous_line;
    // Overrides of keys inside the replaced value no longer describe anything.
    for (auto it = overrides_.begin(); it != overrides_.end();) {
        const std::string& other = it->first;
        const bool inside = other.size() > key.size() && other.compare(0, key.size(), key) == 0 &&
                            (other[key.size()] == '.' || other[key.size()] == '[');
        it = inside ? overrides_.erase(it) : std::next(it);
    }
    overrides_[key] = assignment;
}

}  // namespace flexloc::engine
