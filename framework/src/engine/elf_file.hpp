// flexloc engine: the one ELF reader of the plugin host. It reads a candidate plugin library's
// headers without loading it: the layout check before dlopen, and the sections the host reads
// from the file (the ABI tag, plugin_abi.hpp).
//
// dlopen maps each loadable segment of a shared library straight from the file; a segment that
// reaches past the end of a truncated file is still mapped, and the first touch of the missing
// pages kills the process with SIGBUS. So a candidate library's ELF header, program headers and
// segments (and its section header table) must lie inside the file before it is opened.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

namespace flexloc::engine {

/// A section's contents as read by ElfFile::section.
struct ElfSection {
    enum class Status {
        found,      ///< `contents` holds the section's bytes
        absent,     ///< no section of that name
        malformed,  ///< a section of that name that cannot be read (`detail` says why)
    };
    Status status = Status::absent;
    std::string contents;
    std::string detail;
};

/// A shared library file's ELF headers, read and checked against the file size on construction.
/// Never throws for a bad file: layout_problem() says what is wrong with it.
class ElfFile {
public:
    explicit ElfFile(const std::string& path);
    ~ElfFile();
    ElfFile(const ElfFile&) = delete;
    ElfFile& operator=(const ElfFile&) = delete;

    /// Why the file cannot be a loadable shared library for this process (unreadable, not ELF,
    /// another class or byte order, not a shared object, headers or segments past the end of the
    /// file); nullopt when its layout is consistent with its size.
    const std::optional<std::string>& layout_problem() const { return problem_; }

    /// The section named `name`, read from the file's section table (at most `max_size` bytes,
    /// a larger one is malformed). A file with a layout problem has no sections.
    ElfSection section(const std::string& name, std::uint64_t max_size) const;

private:
    std::optional<std::string> check_layout();

    int fd_ = -1;
    std::uint64_t file_size_ = 0;
    std::uint64_t section_table_offset_ = 0;
    unsigned section_count_ = 0;
    unsigned section_names_index_ = 0;
    std::optional<std::string> problem_;
};

}  // namespace flexloc::engine
