// The run configuration (flexloc/engine/config.hpp): loading, lookups, locations, sections and plugin
// names. Overrides, value checking, the TOML writer and "did you mean" are in config_*.cpp.
#include "flexloc/engine/config.hpp"

#include "engine/config_internal.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>

namespace flexloc::engine {

namespace config_detail {

// ---- dotted paths and descriptions (config_internal.hpp) ------------------------------------

bool is_bare_key_char(char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
}

// Parses "a.b[2].c"; returns nullopt (with `problem` set) when malformed.
std::optional<std::vector<PathSegment>> parse_path(const std::string& text, std::string* problem) {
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

std::string join(const std::vector<std::string>& items, const std::string& separator) {
    std::string out;
    for (const auto& item : items) out += (out.empty() ? "" : separator) + item;
    return out;
}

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

}  // namespace config_detail

using namespace config_detail;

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

// ---- sections ---------------------------------------------------------------------------------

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

int Config::array_size(const std::string& name) const {
    const toml::node* found = node(name);
    if (!found) return 0;
    const toml::array* array = found->as_array();
    if (!array || (!array->empty() && !array->is_array_of_tables()))
        throw error(name, fmt::format("must be an array of tables, but is {}", describe_node(*found)),
                    fmt::format("write each entry as a [[{}]] section", name));
    return static_cast<int>(array->size());
}

}  // namespace flexloc::engine
