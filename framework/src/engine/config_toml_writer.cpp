// The configuration after overrides as TOML (Config::resolved_toml, DIR/config.toml of a run).
#include "flexloc/engine/config.hpp"

#include "engine/config_internal.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace flexloc::engine {

using namespace config_detail;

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
