#include "engine/elf_file.hpp"

#include <fmt/format.h>

#include <cerrno>
#include <cstring>
#include <elf.h>
#include <fcntl.h>
#include <limits>
#include <sys/stat.h>
#include <unistd.h>
#include <vector>

namespace flexloc::engine {

namespace {

#if UINTPTR_MAX == 0xffffffffffffffffu
using ElfHeader = Elf64_Ehdr;
using ProgramHeader = Elf64_Phdr;
using SectionHeader = Elf64_Shdr;
constexpr unsigned char kHostClass = ELFCLASS64;
#else
using ElfHeader = Elf32_Ehdr;
using ProgramHeader = Elf32_Phdr;
using SectionHeader = Elf32_Shdr;
constexpr unsigned char kHostClass = ELFCLASS32;
#endif

constexpr unsigned char host_byte_order() {
#if __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
    return ELFDATA2LSB;
#else
    return ELFDATA2MSB;
#endif
}

// Reads exactly `size` bytes at `offset`; false on a short read or an error (errno kept).
bool read_at(int fd, void* out, std::size_t size, std::uint64_t offset) {
    auto* bytes = static_cast<char*>(out);
    std::size_t done = 0;
    while (done < size) {
        const ssize_t n = ::pread(fd, bytes + done, size - done, static_cast<off_t>(offset + done));
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) return false;
        done += static_cast<std::size_t>(n);
    }
    return true;
}

// offset + count * entry <= file_size, without overflow.
bool table_fits(std::uint64_t offset, std::uint64_t count, std::uint64_t entry, std::uint64_t file_size) {
    if (offset > file_size) return false;
    if (entry != 0 && count > (file_size - offset) / entry) return false;
    return true;
}

const char* segment_name(std::uint32_t type) {
    switch (type) {
        case PT_LOAD: return "loadable segment";
        case PT_DYNAMIC: return "dynamic section";
        case PT_INTERP: return "interpreter segment";
        case PT_NOTE: return "note segment";
        default: return "segment";
    }
}

}  // namespace

ElfFile::ElfFile(const std::string& path) : fd_(::open(path.c_str(), O_RDONLY | O_CLOEXEC)) {
    if (fd_ < 0)
        problem_ = fmt::format("cannot open it: {}", std::strerror(errno));
    else
        problem_ = check_layout();
}

ElfFile::~ElfFile() {
    if (fd_ >= 0) ::close(fd_);
}

std::optional<std::string> ElfFile::check_layout() {
    struct stat info {};
    if (::fstat(fd_, &info) != 0) return fmt::format("cannot stat it: {}", std::strerror(errno));
    if (!S_ISREG(info.st_mode)) return std::string("not a regular file");
    file_size_ = static_cast<std::uint64_t>(info.st_size);

    ElfHeader header{};
    if (file_size_ < sizeof header || !read_at(fd_, &header, sizeof header, 0))
        return fmt::format("not a shared library: {} bytes, shorter than an ELF header ({} bytes)", file_size_,
                           sizeof header);
    if (std::memcmp(header.e_ident, ELFMAG, SELFMAG) != 0) return std::string("not an ELF file (no ELF magic number)");
    if (header.e_ident[EI_CLASS] != kHostClass)
        return fmt::format("ELF class {} does not match this {}-bit process", int(header.e_ident[EI_CLASS]),
                           8 * sizeof(void*));
    if (header.e_ident[EI_DATA] != host_byte_order()) return std::string("ELF byte order does not match this machine");
    if (header.e_type != ET_DYN) return fmt::format("not a shared object (ELF type {})", header.e_type);
    if (header.e_phnum == 0) return std::string("no program headers: nothing to load");
    if (header.e_phentsize != sizeof(ProgramHeader))
        return fmt::format("program header entries of {} bytes (expected {})", header.e_phentsize, sizeof(ProgramHeader));
    if (header.e_shoff != 0 && header.e_shnum != 0 && header.e_shentsize != sizeof(SectionHeader))
        return fmt::format("section header entries of {} bytes (expected {})", header.e_shentsize, sizeof(SectionHeader));

    const auto truncated = [&](const std::string& what, std::uint64_t end) {
        return fmt::format("truncated: the {} ends at byte {} but the file has {} bytes", what, end, file_size_);
    };
    if (!table_fits(header.e_phoff, header.e_phnum, header.e_phentsize, file_size_))
        return truncated("program header table",
                         static_cast<std::uint64_t>(header.e_phoff) + std::uint64_t{header.e_phnum} * header.e_phentsize);
    if (header.e_shoff != 0 && !table_fits(header.e_shoff, header.e_shnum, header.e_shentsize, file_size_))
        return truncated("section header table",
                         static_cast<std::uint64_t>(header.e_shoff) + std::uint64_t{header.e_shnum} * header.e_shentsize);

    for (unsigned k = 0; k < header.e_phnum; ++k) {
        ProgramHeader segment{};
        errno = 0;
        if (!read_at(fd_, &segment, sizeof segment, header.e_phoff + std::uint64_t{k} * sizeof segment))
            return fmt::format("cannot read program header {}: {}", k, errno ? std::strerror(errno) : "short read");
        if (segment.p_filesz == 0) continue;
        if (!table_fits(segment.p_offset, 1, segment.p_filesz, file_size_)) {
            const std::uint64_t end = segment.p_offset > std::numeric_limits<std::uint64_t>::max() - segment.p_filesz
                                          ? std::numeric_limits<std::uint64_t>::max()
                                          : std::uint64_t{segment.p_offset} + segment.p_filesz;
            return truncated(fmt::format("{} {}", segment_name(segment.p_type), k), end);
        }
    }
    if (header.e_shoff != 0) {
        section_table_offset_ = header.e_shoff;
        section_count_ = header.e_shnum;
        section_names_index_ = header.e_shstrndx;
    }
    return std::nullopt;
}

ElfSection ElfFile::section(const std::string& name, std::uint64_t max_size) const {
    ElfSection result;
    if (problem_) {
        result.detail = *problem_;
        return result;
    }
    const auto malformed = [&](const std::string& why) {
        result.status = ElfSection::Status::malformed;
        result.detail = why;
        return result;
    };
    if (section_count_ == 0) {
        result.detail = "no section table";
        return result;
    }
    if (section_names_index_ >= section_count_) return malformed("no section name table");
    // The table lies inside the file (check_layout).
    std::vector<SectionHeader> sections(section_count_);
    if (!read_at(fd_, sections.data(), sections.size() * sizeof(SectionHeader), section_table_offset_))
        return malformed("cannot read the section table");
    const SectionHeader& names = sections[section_names_index_];
    if (!table_fits(names.sh_offset, 1, names.sh_size, file_size_)) return malformed("truncated section name table");
    std::string name_table(names.sh_size, '\0');
    if (!read_at(fd_, name_table.data(), name_table.size(), names.sh_offset))
        return malformed("cannot read the section name table");

    for (const SectionHeader& s : sections) {
        if (s.sh_name >= name_table.size() || name_table.compare(s.sh_name, name.size() + 1, name.c_str(), name.size() + 1) != 0)
            continue;
        if (s.sh_type == SHT_NOBITS || s.sh_size > max_size || !table_fits(s.sh_offset, 1, s.sh_size, file_size_))
            return malformed(fmt::format("its {} section is malformed ({} bytes)", name, s.sh_size));
        result.contents.assign(s.sh_size, '\0');
        if (!read_at(fd_, result.contents.data(), result.contents.size(), s.sh_offset))
            return malformed(fmt::format("its {} section cannot be read", name));
        result.status = ElfSection::Status::found;
        return result;
    }
    result.detail = fmt::format("no {} section", name);
    return result;
}

}  // namespace flexloc::engine
