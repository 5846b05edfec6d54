#include "engine/plugin_abi.hpp"

#include "engine/elf_file.hpp"

#include "flexloc/plugin.hpp"  // FLEXLOC_ABI_SECTION

#include <fmt/format.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <map>
#include <utility>

namespace flexloc::engine {

namespace {

// A tag is short; a section far larger than this is not one of ours.
constexpr std::uint64_t kMaxTagSize = 4096;

std::vector<std::pair<std::string, std::string>> split_tag(const std::string& tag) {
    std::vector<std::pair<std::string, std::string>> parts;
    std::size_t begin = 0;
    while (begin <= tag.size()) {
        const std::size_t end = std::min(tag.find(';', begin), tag.size());
        const std::string part = tag.substr(begin, end - begin);
        if (!part.empty()) {
            const std::size_t eq = part.find('=');
            if (eq == std::string::npos)
                parts.emplace_back(part, "");
            else
                parts.emplace_back(part.substr(0, eq), part.substr(eq + 1));
        }
        begin = end + 1;
    }
    return parts;
}

std::string meaning_of(const std::string& key) {
    static const std::map<std::string, std::string> meanings = {
        {"sdk", "SDK version"},
        {"headers", "SDK headers (hash of include/flexloc/*.hpp)"},
        {"compiler", "compiler"},
        {"stdlib", "C++ standard library ABI (_GLIBCXX_USE_CXX11_ABI)"},
        {"eigen", "Eigen version"},
        {"eigen_align", "Eigen's allocation alignment (EIGEN_MAX_ALIGN_BYTES; find_package(flexloc) sets it)"},
    };
    const auto found = meanings.find(key);
    return found != meanings.end() ? found->second : key;
}

}  // namespace

AbiTagRead read_abi_tag(const std::string& path) {
    AbiTagRead result;
    const ElfFile file(path);
    if (file.layout_problem()) {
        result.detail = *file.layout_problem();
        return result;
    }
    ElfSection section = file.section(FLEXLOC_ABI_SECTION, kMaxTagSize);
    if (section.status != ElfSection::Status::found) {
        result.status = AbiTagRead::Status::no_tag;
        result.detail = section.detail;
        return result;
    }
    section.contents.resize(std::strlen(section.contents.c_str()));  // the tag is one NUL-terminated string
    result.status = AbiTagRead::Status::tag;
    result.tag = std::move(section.contents);
    return result;
}

std::vector<AbiDifference> abi_differences(const std::string& plugin_tag, const std::string& host_tag) {
    const auto plugin_parts = split_tag(plugin_tag);
    const auto host_parts = split_tag(host_tag);
    std::map<std::string, std::string> plugin_values(plugin_parts.begin(), plugin_parts.end());
    std::vector<AbiDifference> out;
    for (const auto& [key, host_value] : host_parts) {
        const auto found = plugin_values.find(key);
        const std::string plugin_value = found != plugin_values.end() ? found->second : "(missing)";
        if (plugin_value != host_value) out.push_back({key, meaning_of(key), plugin_value, host_value});
        if (found != plugin_values.end()) plugin_values.erase(found);
    }
    for (const auto& [key, plugin_value] : plugin_parts)
        if (plugin_values.count(key)) out.push_back({key, meaning_of(key), plugin_value, "(missing)"});
    if (out.empty() && plugin_tag != host_tag) out.push_back({"tag", "ABI tag", plugin_tag, host_tag});
    return out;
}

std::string describe_abi_mismatch(const std::vector<AbiDifference>& differences) {
    std::string message = "ABI mismatch:";
    for (const AbiDifference& d : differences)
        message += fmt::format(" {} differs (plugin '{}', this flexloc '{}');", d.what, d.plugin, d.host);
    message.pop_back();
    message += " - rebuild the plugin against this flexloc's SDK with the same compiler and flags "
               "(find_package(flexloc) from its install prefix, docs/writing-plugins.md)";
    return message;
}

}  // namespace flexloc::engine
