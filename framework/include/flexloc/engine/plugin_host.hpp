// flexloc engine library: finds, checks and loads the plugin libraries (Boost.DLL) and creates
// objects from them.
//
// Thread-safety: libraries are loaded by the constructor only; afterwards every const member
// (find, the factories) may be called from several threads at once. The objects it creates are
// independent, but each one belongs to one thread at a time.
//
// Each library is checked before it is loaded: its ABI tag, read from the file (plugin_abi.hpp),
// must equal the host's FLEXLOC_ABI_TAG part by part; once loaded, flexloc_plugin() returns its
// PluginDescriptor. A library that fails any step is recorded as a LoadFailure and skipped; the
// others still load. Objects created from a plugin hold a reference to their library, so the
// library stays loaded while any of its objects lives, even after the PluginHost is gone.
//
// By default a loaded plugin library is never unmapped (RTLD_NODELETE): an exception thrown by
// plugin code carries a vtable (and type_info) inside the library, and the usual error path
// destroys the host and every plugin object while unwinding, before the handler in main() reads
// the message. Unmapping there would crash. (Most C++ plugins cannot be unloaded anyway: GCC's
// STB_GNU_UNIQUE symbols pin them.) LibraryLifetime::while_used unloads a library with its last
// object; the tests use it to check that objects keep their library alive.
#pragma once

#include "flexloc/plugin.hpp"

#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace boost::dll {
class shared_library;
}

namespace flexloc::engine {

/// The ABI tag the host expects from every plugin (defined in version.cpp).
const char* host_abi_tag();

/// A library that was found but not loaded as a plugin.
struct LoadFailure {
    std::string path;    ///< the library file
    std::string symbol;  ///< the step that failed: "elf" (layout vs file size), "flexloc_abi_tag" (read before loading), "dlopen", "flexloc_plugin"
    std::string reason;  ///< what is wrong with the file, the differing ABI parts, dlerror text, or the exception text
};

/// When a plugin library may be unmapped.
enum class LibraryLifetime {
    process,     ///< never (default): exceptions from plugin code stay valid after unwinding
    while_used,  ///< with the last object created from it (and the host)
};

class PluginHost {
public:
    /// `<dir of executable>/../lib/flexloc/plugins`, then each entry of FLEXLOC_PLUGIN_PATH
    /// (colon separated) in order. A relative or empty `executable_path` (argv[0] run via PATH or
    /// from a relative directory) is replaced by /proc/self/exe.
    static std::vector<std::string> default_directories(const std::string& executable_path);

    /// Scans each directory (missing ones are skipped) for `*.so`, in directory order and then by
    /// file name. When two libraries declare the same plugin name and kind, the first one wins and
    /// the second is a LoadFailure.
    explicit PluginHost(const std::vector<std::string>& directories,
                        LibraryLifetime lifetime = LibraryLifetime::process);
    ~PluginHost();
    PluginHost(const PluginHost&) = delete;
    PluginHost& operator=(const PluginHost&) = delete;
    PluginHost(PluginHost&&) noexcept;
    PluginHost& operator=(PluginHost&&) noexcept;

    /// The loaded plugins, sorted by kind, then name.
    std::vector<PluginInfo> plugins() const;
    /// The libraries that could not be loaded as plugins, in scan order.
    const std::vector<LoadFailure>& failures() const { return failures_; }
    /// The directories that were scanned.
    const std::vector<std::string>& directories() const { return directories_; }

    /// The descriptor of a loaded plugin. Throws PluginError naming the available plugins of that
    /// kind (and the libraries that failed to load, if any).
    const PluginDescriptor& find(const std::string& name, PluginKind kind) const;
    /// The library file a loaded plugin came from (throws like find()).
    const std::string& library_path(const std::string& name, PluginKind kind) const;

    // Factories. The returned objects keep their library loaded. Exceptions thrown by a plugin's
    // factory (ConfigError in particular) propagate unchanged.
    std::shared_ptr<StructureModel> create_structure(const std::string& name, const StructureSetup& setup) const;
    std::shared_ptr<ControllerObjective> create_controller(const std::string& name,
                                                           const ParameterSet& parameters) const;
    std::shared_ptr<Optimizer> create_optimizer(const std::string& name, const ParameterSet& parameters) const;
    std::shared_ptr<ConstraintSet> create_constraints(const std::string& name, const ConstraintSetup& setup) const;
    std::shared_ptr<Weighting> create_weighting(const std::string& name, const WeightingSetup& setup) const;

private:
    struct LoadedPlugin {
        std::shared_ptr<boost::dll::shared_library> library;
        const PluginDescriptor* descriptor = nullptr;
        std::string path;
    };

    void load_library(const std::string& path);
    const LoadedPlugin& loaded(const std::string& name, PluginKind kind) const;

    std::vector<std::string> directories_;
    LibraryLifetime lifetime_;
    std::map<std::pair<PluginKind, std::string>, LoadedPlugin> plugins_;
    std::vector<LoadFailure> failures_;
};

}  // namespace flexloc::engine
