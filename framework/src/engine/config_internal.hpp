// Internal to the engine's config units (config.cpp, config_overrides.cpp, config_values.cpp,
// config_toml_writer.cpp): dotted paths and the wording shared by their error messages.
#pragma once

#include <toml++/toml.h>

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

namespace flexloc::engine::config_detail {

/// One step of a dotted path: a key, optionally followed by a 1-based array index.
struct PathSegment {
    std::string key;
    int index = 0;  ///< 0: no index
};

/// A character of a bare TOML key: letters, digits, '_' and '-'.
bool is_bare_key_char(char c);
/// Parses "a.b[2].c"; returns nullopt (with `problem` set) when malformed.
std::optional<std::vector<PathSegment>> parse_path(const std::string& text, std::string* problem = nullptr);
/// The first `count` segments written back as "a.b[2]".
std::string canonical_path(const std::vector<PathSegment>& segments, std::size_t count);
std::string canonical_path(const std::vector<PathSegment>& segments);
/// How a section is written in a TOML file, for fixes: "[controller]" or "[[actuator]] entry 2".
std::string section_header(const std::string& section);
std::string join(const std::vector<std::string>& items, const std::string& separator = ", ");
/// What a node is, for error messages: "a string (\"x\")", "an integer (3)", "a table", ...
std::string describe_node(const toml::node& node);

}  // namespace flexloc::engine::config_detail
