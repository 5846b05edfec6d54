#include "engine/plugin_abi.hpp"

#include "flexloc/plugin.hpp"  // FLEXLOC_ABI_SECTION

#include <elf.h>
#include <fmt/format.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <map>
#include <utility>

namespace flexloc::engine {

namespace {

// A tag is short; a section far larger than this is not one of ours.
constexpr std::uint64_t kMaxTagSize = 4096;

// Reads `size` bytes at `offset` into `out`; false when the file is shorter.
bool read_at(std::ifstream& in, std::uint64_t offset, void* out, std::uint64_t size) {
    in.clear();
    in.seekg(static_cast<std::streamoff>(offset));
    in.read(static_cast<char*>(out), static_cast<std::streamsize>(size));
    return in.good() || (in.eof() && static_cast<std::uint64_t>(in.gcount()) == size);
}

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
    };
    const auto found = meanings.find(key);
    return found != meanings.end() ? found->second : key;
}

}  // namespace

AbiTagRead read_abi_tag(const std::string& path) {
    AbiTagRead result;
    std::ifstream in(path, std::ios::binary);
    if (!in) {
        result.detail = "cannot open the file";
        return result;
    }
    in.seekg(0, std::ios::end);
    const auto file_size = static_cast<std::uint64_t>(in.tellg());

    Elf64_Ehdr header{};
    if (file_size < sizeof header || !read_at(in, 0, &header, sizeof header) ||
        std::memcmp(header.e_ident, ELFMAG, SELFMAG) != 0) {
        result.detail = "not an ELF file";
        return result;
    }
    if (header.e_ident[EI_CLASS] != ELFCLASS64 || header.e_ident[EI_DATA] != ELFDATA2LSB) {
        result.detail = "not a 64-bit little-endian ELF file";
        return result;
    }
    const std::uint64_t table_size = std::uint64_t{header.e_shnum} * sizeof(Elf64_Shdr);
    if (header.e_shentsize != sizeof(Elf64_Shdr) || header.e_shnum == 0 || header.e_shstrndx >= header.e_shnum ||
        header.e_shoff > file_size || table_size > file_size - header.e_shoff) {
        result.detail = "no readable section table";
        return result;
    }
    std::vector<Elf64_Shdr> sections(header.e_shnum);
    if (!read_at(in, header.e_shoff, sections.data(), table_size)) {
        result.detail = "truncated section table";
        return result;
    }
    const Elf64_Shdr& names = sections[header.e_shstrndx];
    if (names.sh_offset > file_size || names.sh_size > file_size - names.sh_offset) {
        result.detail = "truncated section name table";
        return result;
    }
    std::string name_table(names.sh_size, '\0');
    if (!read_at(in, names.sh_offset, name_table.data(), names.sh_size)) {
        result.detail = "truncated section name table";
        return result;
    }

    for (const Elf64_Shdr& section : sections) {
        if (section.sh_name >= name_table.size()) continue;
        if (std::strcmp(name_table.c_str() + section.sh_name, FLEXLOC_ABI_SECTION) != 0) continue;
        if (section.sh_size > kMaxTagSize || section.sh_offset > file_size ||
            section.sh_size > file_size - section.sh_offset || section.sh_type == SHT_NOBITS) {
            result.status = AbiTagRead::Status::no_tag;
            result.detail = fmt::format("its {} section is malformed ({} bytes)", FLEXLOC_ABI_SECTION, section.sh_size);
            return result;
        }
        std::string text(section.sh_size, '\0');
        if (!read_at(in, section.sh_offset, text.data(), section.sh_size)) {
            result.status = AbiTagRead::Status::no_tag;
            result.detail = fmt::format("its {} section is truncated", FLEXLOC_ABI_SECTION);
            return result;
        }
        text.resize(std::strlen(text.c_str()));  // the tag is one NUL-terminated string
        result.status = AbiTagRead::Status::tag;
        result.tag = std::move(text);
        return result;
    }
    result.status = AbiTagRead::Status::no_tag;
    result.detail = fmt::format("no {} section", FLEXLOC_ABI_SECTION);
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
