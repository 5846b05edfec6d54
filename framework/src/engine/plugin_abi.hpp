// flexloc engine: the plugin ABI tag (docs/design.md, "Plugin ABI"), read from a plugin file
// without loading it and compared with the host's, part by part.
//
// FLEXLOC_PLUGIN stores the tag (FLEXLOC_ABI_TAG, "sdk=...;headers=...;compiler=...;stdlib=...;
// eigen=...") in the ELF section FLEXLOC_ABI_SECTION. Reading it from the file's section table
// runs no code of the library: a plugin built against another SDK, compiler or C++ library ABI is
// refused before dlopen (which would run its static constructors, or fail on a mangled symbol).
// The file is parsed once, by the ELF reader that also checks its layout (engine/elf_file.hpp).
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace flexloc::engine {

/// What the tag section of a file says.
struct AbiTagRead {
    enum class Status {
        tag,            ///< `tag` holds the section's text
        no_tag,         ///< a loadable ELF file without a readable section: not a flexloc plugin (or an SDK 1 one)
        not_loadable,   ///< the file fails the ELF layout check (engine/elf_file.hpp): dlopen is not tried
    };
    Status status = Status::not_loadable;
    std::string tag;
    std::string detail;  ///< why not_loadable / no_tag, for messages
};

/// Reads the FLEXLOC_ABI_SECTION of a shared object through the ELF reader (engine/elf_file.hpp),
/// which first checks the file's layout against its size.
AbiTagRead read_abi_tag(const std::string& path);

/// One part of the tag that differs between a plugin and the host.
struct AbiDifference {
    std::string key;     ///< "sdk", "headers", "compiler", "stdlib", "eigen", or a key only one side has
    std::string what;    ///< what the key means, e.g. "SDK headers (hash of include/flexloc/*.hpp)"
    std::string plugin;  ///< the plugin's value ("(missing)" when it has none)
    std::string host;    ///< the host's value
};

/// The parts in which two tags differ, in the host tag's key order (empty when they are equal).
std::vector<AbiDifference> abi_differences(const std::string& plugin_tag, const std::string& host_tag);

/// A message for a LoadFailure: every differing part with both values and how to fix it.
std::string describe_abi_mismatch(const std::vector<AbiDifference>& differences);

}  // namespace flexloc::engine
