// flexloc engine: a plugin file's ELF layout checked against its size before dlopen.
//
// dlopen maps each loadable segment of a shared library straight from the file; a segment that
// reaches past the end of a truncated file is still mapped, and the first touch of the missing
// pages kills the process with SIGBUS. So a candidate library's ELF header, program headers and
// segments (and its section header table) must lie inside the file before it is opened.
#pragma once

#include <optional>
#include <string>

namespace flexloc::engine {

/// Why the file at `path` cannot be a loadable shared library for this process (not ELF, another
/// class or byte order, not a shared object, headers or segments past the end of the file, or
/// unreadable); nullopt when its layout is consistent with its size.
std::optional<std::string> elf_layout_problem(const std::string& path);

}  // namespace flexloc::engine
