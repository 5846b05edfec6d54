// flexloc engine library: the run configuration (TOML) with command-line overrides.
// Thread-safety: the const members may be called from several threads at once; apply_override
// must not run concurrently with anything else on the same Config (copy it instead).
//
// The host reads every plugin section through `parameters()`, which validates the section against
// the plugin's declared ParameterSpecs and turns each problem into a ConfigError naming the file,
// line and full dotted key (or the `--set` assignment that supplied the value).
#pragma once

#include "flexloc/errors.hpp"
#include "flexloc/parameters.hpp"

#include <toml++/toml.h>

#include <map>
#include <string>
#include <vector>

namespace flexloc::engine {

/// A wrong command-line argument (--x, --grid, ...): the CLI exits with code 2, as for a config error.
class UsageError : public Error {
public:
    using Error::Error;
};

/// The config's top-level layout: sections ([name]) and arrays of tables ([[name]]).
inline const std::vector<std::string> kTables = {"structure", "weights", "controller", "optimizer", "case"};
inline const std::vector<std::string> kArrays = {"actuator", "disturbance", "constraints"};

/// `--set NAME=value` where NAME is a design variable (`pair1.x`, as `flexloc info` lists them)
/// rather than a config key: the start value of that variable.
struct DesignStart {
    double value = 0.0;
    std::string assignment;  ///< as given, for error locations
};

class Config {
public:
    /// Parses a TOML file. A missing/unreadable file or a syntax error is a ConfigError
    /// (syntax errors carry toml++'s description, line and column).
    static Config load(const std::string& path);
    /// Parses TOML text; `source_name` stands in for the file name in error locations.
    static Config parse(const std::string& text, const std::string& source_name);

    /// Applies `key=value` from `--set`. Keys are dotted, array-of-tables entries 1-based:
    /// `controller.alpha=30`, `actuator[2].position=0.3` (`actuator[N+1]` appends an entry).
    /// The value is a TOML value (`30`, `"text"`, `[0.1, 0.2]`, `{num=[10], den=[0.03,1]}`);
    /// text that is not valid TOML is taken as a bare string. Later errors about the key name
    /// `--set <assignment>` as their location. A malformed assignment is a ConfigError (key "--set").
    /// A key `name.coordinate` whose first part is not a section (kTables, kArrays) names a design
    /// variable: its number is recorded in design_starts(), which load_case applies to the start.
    void apply_override(const std::string& assignment);
    /// The design-variable starts given by --set (variable name -> value), checked by load_case.
    const std::map<std::string, DesignStart>& design_starts() const { return design_starts_; }

    /// Every top-level key must be one of the known tables ([name]) or known arrays of tables
    /// ([[name]]); anything else is a ConfigError with a "did you mean" suggestion when one is close.
    void check_sections(const std::vector<std::string>& known_tables,
                        const std::vector<std::string>& known_arrays) const;

    /// True when the section (dotted path, e.g. "controller" or "actuator[2]") exists.
    bool has(const std::string& section) const;

    /// The `plugin` key of a section. When it is absent, `default_name` is returned; without a
    /// default that is a ConfigError naming the section and how to fix it.
    std::string plugin_name(const std::string& section, const std::string& default_name = "") const;

    /// Validates a section against `specs` and returns its values with defaults filled in.
    /// Keys in `ignored_keys` are skipped (read by the engine itself). A missing section is
    /// treated as empty (defaults apply, required keys are reported missing).
    ParameterSet parameters(const std::string& section, const std::vector<ParameterSpec>& specs,
                            const std::vector<std::string>& ignored_keys = {"plugin"}) const;

    /// Number of entries of an array of tables ([[actuator]]); 0 when absent.
    int array_size(const std::string& name) const;
    /// Validates entry `index0` (0-based) of an array of tables; its section is "name[index0+1]".
    ParameterSet array_entry(const std::string& name, int index0, const std::vector<ParameterSpec>& specs,
                             const std::vector<std::string>& ignored_keys = {}) const;

    /// The table at a dotted path, or nullptr when absent or not a table (for keys the engine
    /// reads itself).
    const toml::table* table(const std::string& section) const;
    /// The node at a dotted path (e.g. "weights.control", "actuator[1].weight"), or nullptr.
    const toml::node* node(const std::string& dotted_key) const;
    /// Where a key (or section) came from: its line in the file, or `--set ...` for overrides.
    SourceLocation location(const std::string& dotted_key) const;
    /// A ConfigError about `dotted_key` at its location.
    ConfigError error(const std::string& dotted_key, const std::string& problem, const std::string& fix) const;

    const toml::table& root() const { return root_; }
    /// The configuration after overrides, as TOML (written to the run directory).
    std::string resolved_toml() const;
    /// The file the configuration was read from.
    const std::string& path() const { return path_; }
    /// The applied overrides: canonical dotted key -> assignment as given.
    const std::map<std::string, std::string>& overrides() const { return overrides_; }

private:
    Config(std::string path, toml::table root) : path_(std::move(path)), root_(std::move(root)) {}
    void write_table(std::string& out, const toml::table& table, const std::string& path,
                     const std::string& header) const;

    std::string path_;
    toml::table root_;
    std::map<std::string, std::string> overrides_;
    std::map<std::string, DesignStart> design_starts_;
    std::map<std::string, int> override_original_lines_;  ///< file line of each value --set replaced
};

/// The values of `study --vary KEY=V1,V2,...`: `list` split at the commas that separate TOML
/// values, i.e. those outside brackets, braces and quoted strings, so inline tables and lists are
/// single values ("{num = [10], den = [0.01, 1]},{num = [10], den = [0.02, 1]}" is two values).
/// Each value is trimmed. An empty value or an unclosed bracket, brace or quote is a ConfigError
/// located at `origin` (e.g. "--vary controller.alpha=1,,2").
std::vector<std::string> split_value_list(const std::string& list, const std::string& origin);

/// Edit distance (with adjacent transpositions, case-insensitive) used for "did you mean".
int edit_distance(const std::string& a, const std::string& b);
/// The candidate closest to `word` when it is close enough to be a likely typo, else "".
std::string closest_match(const std::string& word, const std::vector<std::string>& candidates);

}  // namespace flexloc::engine
