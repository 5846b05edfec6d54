#include "flexloc/engine/config.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <sstream>

namespace flexloc::engine {

namespace {

// ---- dotted paths ---------------------------------------------------------------------------

// One step of a dotted path: a key, optionally followed by a 1-based array index.
struct PathSegment {
    std::string key;
    int index = 0;  // 0: no index
};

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

bool is_bare_key_char(char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
}

// Parses "a.b[2].c"; returns nullopt (with `problem` set) when malformed.
std::optional<std::vector<PathSegment>> parse_path(const std::string& text, std::string* problem = nullptr) {
    auto fail = [&](std::string why) -> std::optional<std::vector<PathSegment>> {
        if (problem) *problem = std::move(why);
        return std::nullopt;
    };
    std::vector<PathSegment> segments;
    std::size_t i = 0;
    if (text.empty()) return fail("the key is empty");
    while (true) {
        PathSegment segment;
        while (i < text.size() && is_bare_key_char(text[i])) segment.key += text[i++];
        if (segment.key.empty())
            return fail(i < text.size() ? fmt::format("unexpected '{}' at position {}", text[i], i + 1)
                                        : std::string("the key ends with '.'"));
        if (i < text.size() && text[i] == '[') {
            ++i;
            std::string digits;
            while (i < text.size() && std::isdigit(static_cast<unsigned char>(text[i]))) digits += text[i++];
            if (digits.empty() || i >= text.size() || text[i] != ']')
                return fail(fmt::format("'{}[' must be followed by an entry number and ']'", segment.key));
            ++i;
            if (digits.size() > 6) return fail(fmt::format("entry number {} is too large", digits));
            segment.index = std::stoi(digits);
            if (segment.index < 1)
                return fail(fmt::format("entries are numbered from 1 ({}[1] is the first)", segment.key));
        }
        segments.push_back(std::move(segment));
        if (i == text.size()) break;
        if (text[i] != '.') return fail(fmt::format("unexpected '{}' at position {}", text[i], i + 1));
        ++i;
    }
    return segments;
}

std::string canonical_path(const std::vector<PathSegment>& segments, std::size_t count) {
    std::string out;
    for (std::size_t k = 0; k < count && k < segments.size(); ++k) {
        if (k) out += '.';
        out += segments[k].key;
        if (segments[k].index) out += fmt::format("[{}]", segments[k].index);
    }
    return out;
}

std::string canonical_path(const std::vector<PathSegment>& segments) {
    return canonical_path(segments, segments.size());
}

// How a section is written in a TOML file, for fixes: "[controller]" or "[[actuator]] entry 2".
std::string section_header(const std::string& section) {
    auto segments = parse_path(section);
    if (!segments || segments->empty()) return fmt::format("[{}]", section);
    const PathSegment& last = segments->back();
    if (last.index) {
        std::string prefix = canonical_path(*segments, segments->size() - 1);
        std::string name = prefix.empty() ? last.key : prefix + "." + last.key;
        return fmt::format("[[{}]] entry {}", name, last.index);
    }
    return fmt::format("[{}]", section);
}

std::string trim(const std::string& text) {
    std::size_t begin = 0, end = text.size();
    while (begin < end && std::isspace(static_cast<unsigned char>(text[begin]))) ++begin;
    while (end > begin && std::isspace(static_cast<unsigned char>(text[end - 1]))) --end;
    return text.substr(begin, end - begin);
}

std::string join(const std::vector<std::string>& items, const std::string& separator = ", ") {
    std::string out;
    for (const auto& item : items) out += (out.empty() ? "" : separator) + item;
    return out;
}

// ---- describing values and expectations -----------------------------------------------------

std::string describe_node(const toml::node& node) {
    if (auto v = node.as_string()) return fmt::format("a string (\"{}\")", v->get());
    if (auto v = node.as_integer()) return fmt::format("an integer ({})", v->get());
    if (auto v = node.as_floating_point()) return fmt::format("a real ({})", v->get());
    if (auto v = node.as_boolean()) return fmt::format("a boolean ({})", v->get());
    if (node.is_array_of_tables()) return "an array of tables";
    if (node.is_array()) return "an array";
    if (node.is_table()) return "a table";
    return "a date/time";
}

std::string format_number(double x) { return fmt::format("{}", x); }

std::string range_text(const ParameterSpec& spec) {
    if (spec.min && spec.max)
        return fmt::format("in {}{}, {}]", spec.min_exclusive ? "(" : "[", format_number(*spec.min),
                           format_number(*spec.max));
    if (spec.min) return fmt::format("{} {}", spec.min_exclusive ? ">" : ">=", format_number(*spec.min));
    if (spec.max) return fmt::format("<= {}", format_number(*spec.max));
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

}  // namespace

// ---- edit distance ----------------------------------------------------------------------------

int edit_distance(const std::string& a_in, const std::string& b_in) {
    auto lower = [](std::string s) {
        for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
        return s;
    };
    const std::string a = lower(a_in), b = lower(b_in);
    const std::size_t n = a.size(), m = b.size();
    // Optimal string alignment: Levenshtein plus adjacent transpositions ("alhpa" -> "alpha" is 1).
    std::vector<std::vector<int>> d(n + 1, std::vector<int>(m + 1, 0));
    for (std::size_t i = 0; i <= n; ++i) d[i][0] = static_cast<int>(i);
    for (std::size_t j = 0; j <= m; ++j) d[0][j] = static_cast<int>(j);
    for (std::size_t i = 1; i <= n; ++i) {
        for (std::size_t j = 1; j <= m; ++j) {
            const int cost = a[i - 1] == b[j - 1] ? 0 : 1;
            d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + cost});
            if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1])
                d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
        }
    }
    return d[n][m];
}

std::string closest_match(const std::string& word, const std::vector<std::string>& candidates) {
    // Short words tolerate fewer edits, otherwise every two-letter key "resembles" every other.
    const int allowed = word.size() <= 3 ? 1 : word.size() <= 6 ? 2 : 3;
    std::string best;
    int best_distance = allowed + 1;
    for (const auto& candidate : candidates) {
        const int distance = edit_distance(word, candidate);
        if (distance < best_distance && distance < static_cast<int>(std::max(word.size(), candidate.size()))) {
            best = candidate;
            best_distance = distance;
        }
    }
    return best;
}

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

// ---- loading ---------------------------------------------------------------------------------

Config Config::parse(const std::string& text, const std::string& source_name) {
    try {
        return Config(source_name, toml::parse(std::string_view(text), std::string_view(source_name)));
    } catch (const toml::parse_error& e) {
        const auto& begin = e.source().begin;
        throw ConfigError(SourceLocation{source_name, static_cast<int>(begin.line), static_cast<int>(begin.column)},
                          "syntax", fmt::format("{} (line {}, column {})", e.description(), begin.line, begin.column),
                          "correct the TOML syntax there (https://toml.io)");
    }
}

Config Config::load(const std::string& path) {
    std::error_code ec;
    if (std::filesystem::is_directory(path, ec))
        throw ConfigError(SourceLocation{path, 0, 0}, "config", "is a directory, not a configuration file",
                          "give the TOML file of the run, e.g. configs/thesis/beam_6_1.toml");
    std::ifstream in(path, std::ios::binary);
    if (!in) {
        const int error_number = errno;
        throw ConfigError(SourceLocation{path, 0, 0}, "config",
                          fmt::format("cannot read the configuration file ({})", std::strerror(error_number)),
                          "check the path; give the TOML file of the run, e.g. configs/thesis/beam_6_1.toml");
    }
    // A case file is a few kilobytes; reading stops at the cap, so /dev/zero or a huge file is
    // refused at once rather than read until memory runs out.
    constexpr std::size_t kMaxConfigBytes = std::size_t{1} << 20;
    std::string text(kMaxConfigBytes + 1, '\0');
    in.read(text.data(), static_cast<std::streamsize>(text.size()));
    if (in.bad()) {
        const int error_number = errno;
        throw ConfigError(SourceLocation{path, 0, 0}, "config",
                          fmt::format("cannot read the configuration file ({})", std::strerror(error_number)),
                          "check the file");
    }
    text.resize(static_cast<std::size_t>(in.gcount()));
    if (text.size() > kMaxConfigBytes)
        throw ConfigError(SourceLocation{path, 0, 0}, "config",
                          fmt::format("the configuration file is larger than {} MiB (a case file is a few kB)",
                                      kMaxConfigBytes >> 20),
                          "give the TOML file of the run, e.g. configs/thesis/beam_6_1.toml");
    return parse(text, path);
}

// ---- lookups -----------------------------------------------------------------------------------

const toml::node* Config::node(const std::string& dotted_key) const {
    auto segments = parse_path(dotted_key);
    if (!segments) return nullptr;
    const toml::node* current = &root_;
    for (const auto& segment : *segments) {
        const toml::table* table = current->as_table();
        if (!table) return nullptr;
        current = table->get(segment.key);
        if (!current) return nullptr;
        if (segment.index) {
            const toml::array* array = current->as_array();
            if (!array || segment.index > static_cast<int>(array->size())) return nullptr;
            current = array->get(static_cast<std::size_t>(segment.index - 1));
        }
    }
    return current;
}

const toml::table* Config::table(const std::string& section) const {
    const toml::node* found = node(section);
    return found ? found->as_table() : nullptr;
}

bool Config::has(const std::string& section) const { return node(section) != nullptr; }

SourceLocation Config::location(const std::string& dotted_key) const {
    auto segments = parse_path(dotted_key);
    if (!segments) return SourceLocation{path_, 0, 0};
    // A value set (or replaced wholesale) by --set: its location is the assignment, since the
    // node's own source position refers to the assignment text, not to the file.
    for (std::size_t count = segments->size(); count >= 1; --count) {
        auto found = overrides_.find(canonical_path(*segments, count));
        if (found != overrides_.end()) return SourceLocation{"--set " + found->second, 0, 0};
    }
    const std::string key = canonical_path(*segments);
    if (const toml::node* found = node(key); found && found->source().begin.line > 0)
        return SourceLocation{path_, static_cast<int>(found->source().begin.line),
                              static_cast<int>(found->source().begin.column)};
    // A section that only exists because --set created keys inside it.
    for (const auto& [override_key, assignment] : overrides_) {
        if (override_key.size() > key.size() && override_key.compare(0, key.size(), key) == 0 &&
            (override_key[key.size()] == '.' || override_key[key.size()] == '['))
            return SourceLocation{"--set " + assignment, 0, 0};
    }
    // An absent key: report its section's place.
    if (segments->size() > 1) return location(canonical_path(*segments, segments->size() - 1));
    return SourceLocation{path_, 0, 0};
}

ConfigError Config::error(const std::string& dotted_key, const std::string& problem, const std::string& fix) const {
    return ConfigError(location(dotted_key), dotted_key, problem, fix);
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

// ---- validation ---------------------------------------------------------------------------------

void Config::check_sections(const std::vector<std::string>& known_tables,
                            const std::vector<std::string>& known_arrays) const {
    auto contains = [](const std::vector<std::string>& list, const std::string& item) {
        return std::find(list.begin(), list.end(), item) != list.end();
    };
    for (const auto& [key_object, node] : root_) {
        const std::string key(key_object.str());
        if (contains(known_tables, key)) {
            if (!node.is_table())
                throw error(key, fmt::format("must be a table, but is {}", describe_node(node)),
                            fmt::format("write it as a [{}] section", key));
            continue;
        }
        if (contains(known_arrays, key)) {
            const toml::array* array = node.as_array();
            if (!array || (!array->empty() && !array->is_array_of_tables()))
                throw error(key, fmt::format("must be an array of tables, but is {}", describe_node(node)),
                            fmt::format("write each entry as a [[{}]] section", key));
            continue;
        }
        std::vector<std::string> candidates = known_tables;
        candidates.insert(candidates.end(), known_arrays.begin(), known_arrays.end());
        const std::string suggestion = closest_match(key, candidates);
        std::string fix;
        if (!suggestion.empty()) {
            fix = contains(known_arrays, suggestion) ? fmt::format("did you mean [[{}]]?", suggestion)
                                                     : fmt::format("did you mean [{}]?", suggestion);
        } else {
            std::vector<std::string> known;
            for (const auto& name : known_tables) known.push_back("[" + name + "]");
            for (const auto& name : known_arrays) known.push_back("[[" + name + "]]");
            fix = "known sections: " + join(known);
        }
        throw error(key, node.is_table() || node.is_array_of_tables() ? "unknown section" : "unknown top-level key",
                    fix);
    }
}

std::string Config::plugin_name(const std::string& section, const std::string& default_name) const {
    const std::string key = section + ".plugin";
    const std::string add = fmt::format("add plugin = \"<name>\" to {} (`flexloc plugins` lists the available ones)",
                                        section_header(section));
    const toml::node* found = node(section);
    if (!found) {
        if (!default_name.empty()) return default_name;
        throw error(section, fmt::format("the {} section is missing", section_header(section)), add);
    }
    const toml::table* table = found->as_table();
    if (!table) throw error(section, fmt::format("must be a table, but is {}", describe_node(*found)), add);
    const toml::node* plugin = table->get("plugin");
    if (!plugin) {
        if (!default_name.empty()) return default_name;
        throw error(key, "no plugin given", add);
    }
    const auto* name = plugin->as_string();
    if (!name) throw error(key, fmt::format("must be a string, but is {}", describe_node(*plugin)), add);
    if (name->get().empty()) throw error(key, "the plugin name is empty", add);
    return name->get();
}

namespace {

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
        if (spec_.max && x > *spec_.max)
            fail(fmt::format("{} is out of range: must be <= {}", subject, format_number(*spec_.max)));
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
        if (spec_.max && x > static_cast<long double>(*spec_.max))
            fail(fmt::format("{} is out of range: must be <= {}", n, format_number(*spec_.max)));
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

int Config::array_size(const std::string& name) const {
    const toml::node* found = node(name);
    if (!found) return 0;
    const toml::array* array = found->as_array();
    if (!array || (!array->empty() && !array->is_array_of_tables()))
        throw error(name, fmt::format("must be an array of tables, but is {}", describe_node(*found)),
                    fmt::format("write each entry as a [[{}]] section", name));
    return static_cast<int>(array->size());
}

ParameterSet Config::array_entry(const std::string& name, int index0, const std::vector<ParameterSpec>& specs,
                                 const std::vector<std::string>& ignored_keys) const {
    const int size = array_size(name);
    if (index0 < 0 || index0 >= size)
        throw Error(fmt::format("engine bug: entry {} of [[{}]] requested, but it has {} entries", index0 + 1, name,
                                size));
    return parameters(fmt::format("{}[{}]", name, index0 + 1), specs, ignored_keys);
}

namespace {

// ---- TOML output ------------------------------------------------------------------------------
// Our own writer rather than toml++'s: toml++ prints doubles with 17 significant digits
// (0.20000000000000001); fmt's shortest round-trip form keeps DIR/config.toml readable and exact.

std::string toml_string(const std::string& text) {
    std::string out = "\"";
    for (const char c : text) {
        switch (c) {
            case '"': out += "\\\""; break;
            case '\\': out += "\\\\"; break;
            case '\n': out += "\\n"; break;
            case '\t': out += "\\t"; break;
            case '\r': out += "\\r"; break;
            default:
                if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f)
                    out += fmt::format("\\u{:04X}", static_cast<unsigned>(static_cast<unsigned char>(c)));
                else
                    out += c;
        }
    }
    return out + "\"";
}

std::string toml_key(std::string_view key) {
    const bool bare = !key.empty() && std::all_of(key.begin(), key.end(), is_bare_key_char);
    return bare ? std::string(key) : toml_string(std::string(key));
}

std::string toml_float(double x) {
    if (std::isnan(x)) return "nan";
    if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
    std::string text = fmt::format("{}", x);
    // "30" would read back as an integer.
    if (text.find_first_of(".eE") == std::string::npos) text += ".0";
    return text;
}

std::string toml_inline_value(const toml::node& node) {
    if (auto v = node.as_string()) return toml_string(v->get());
    if (auto v = node.as_integer()) return fmt::format("{}", v->get());
    if (auto v = node.as_floating_point()) return toml_float(v->get());
    if (auto v = node.as_boolean()) return v->get() ? "true" : "false";
    if (auto array = node.as_array()) {
        std::string out = "[";
        for (std::size_t i = 0; i < array->size(); ++i)
            out += (i ? ", " : "") + toml_inline_value(*array->get(i));
        return out + "]";
    }
    if (auto table = node.as_table()) {
        if (table->empty()) return "{}";
        std::string out = "{ ";
        bool first = true;
        for (const auto& [key, value] : *table) {
            out += (first ? "" : ", ") + toml_key(key.str()) + " = " + toml_inline_value(value);
            first = false;
        }
        return out + " }";
    }
    std::ostringstream out;  // dates and times: toml++ prints them in TOML syntax
    if (auto v = node.as_date()) out << *v;
    if (auto v = node.as_time()) out << *v;
    if (auto v = node.as_date_time()) out << *v;
    return out.str();
}

}  // namespace

// Writes `table`: its plain values first, then its sub-tables and arrays of tables, each group in
// file order, with keys added by --set last. `path` is the table's dotted path
// with entry numbers (for locations), `header` the same in TOML header syntax.
void Config::write_table(std::string& out, const toml::table& table, const std::string& path,
                         const std::string& header) const {
    struct Entry {
        std::string key;
        const toml::node* node;
        int line;
    };
    // Plain values must precede the headers; headers (tables and arrays of tables) may come in any
    // order, so they keep the file's.
    std::vector<Entry> values, sections;
    for (const auto& [key_object, node] : table) {
        const std::string key(key_object.str());
        const std::string key_path = path.empty() ? key : path + "." + key;
        int line = location(key_path).line;
        if (auto replaced = override_original_lines_.find(key_path); replaced != override_original_lines_.end())
            line = replaced->second;  // a replaced value stays where the file had it
        Entry entry{key, &node, line > 0 ? line : std::numeric_limits<int>::max()};
        const bool header = (node.is_table() && !node.as_table()->is_inline()) || node.is_array_of_tables();
        (header ? sections : values).push_back(entry);
    }
    for (auto* group : {&values, &sections})
        std::stable_sort(group->begin(), group->end(), [](const Entry& a, const Entry& b) { return a.line < b.line; });

    for (const auto& entry : values) out += toml_key(entry.key) + " = " + toml_inline_value(*entry.node) + "\n";
    for (const auto& entry : sections) {
        const std::string child_header = header.empty() ? toml_key(entry.key) : header + "." + toml_key(entry.key);
        const std::string child_path = path.empty() ? entry.key : path + "." + entry.key;
        if (const toml::table* child = entry.node->as_table()) {
            out += fmt::format("\n[{}]\n", child_header);
            write_table(out, *child, child_path, child_header);
            continue;
        }
        const toml::array& array = *entry.node->as_array();
        for (std::size_t i = 0; i < array.size(); ++i) {
            out += fmt::format("\n[[{}]]\n", child_header);
            write_table(out, *array.get(i)->as_table(), fmt::format("{}[{}]", child_path, i + 1), child_header);
        }
    }
}

std::string Config::resolved_toml() const {
    std::string out;
    write_table(out, root_, "", "");
    // Drop the blank line a file without top-level values would start with.
    if (!out.empty() && out.front() == '\n') out.erase(0, 1);
    return out;
}

}  // namespace flexloc::engine
