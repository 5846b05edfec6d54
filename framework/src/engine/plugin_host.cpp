#include "flexloc/engine/plugin_host.hpp"

#include "flexloc/engine/config.hpp"  // closest_match
#include "engine/plugin_abi.hpp"

#include <boost/dll/shared_library.hpp>
#include <dlfcn.h>
#include <fmt/format.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <set>
#include <system_error>

namespace flexloc::engine {

namespace {

namespace fs = std::filesystem;

// The text of the last dlopen/dlsym failure; Boost.DLL only reports a generic error code.
std::string last_dl_error(const std::string& fallback) {
    const char* text = ::dlerror();
    return text ? std::string(text) : fallback;
}

// The factory that must be set for a plugin of `kind`.
bool has_factory(const PluginDescriptor& descriptor, PluginKind kind) {
    switch (kind) {
        case PluginKind::structure: return static_cast<bool>(descriptor.create_structure);
        case PluginKind::controller: return static_cast<bool>(descriptor.create_controller);
        case PluginKind::optimizer: return static_cast<bool>(descriptor.create_optimizer);
        case PluginKind::constraints: return static_cast<bool>(descriptor.create_constraints);
        case PluginKind::weighting: return static_cast<bool>(descriptor.create_weighting);
    }
    return false;
}

const char* factory_name(PluginKind kind) {
    switch (kind) {
        case PluginKind::structure: return "create_structure";
        case PluginKind::controller: return "create_controller";
        case PluginKind::optimizer: return "create_optimizer";
        case PluginKind::constraints: return "create_constraints";
        case PluginKind::weighting: return "create_weighting";
    }
    return "create_?";
}

// Wraps a plugin-made object so that its library outlives it: the deleter owns a reference to the
// library and runs the object's destructor (code inside the library) before releasing it.
template <class T>
std::shared_ptr<T> keep_library_loaded(std::unique_ptr<T> object, std::shared_ptr<boost::dll::shared_library> library,
                                       const std::string& plugin_name) {
    if (!object) throw PluginError(fmt::format("plugin '{}' returned no object from its factory", plugin_name));
    return std::shared_ptr<T>(object.release(), [library = std::move(library)](T* raw) { delete raw; });
}

}  // namespace

std::vector<std::string> PluginHost::default_directories(const std::string& executable_path) {
    std::error_code ec;
    fs::path executable(executable_path);
    if (executable.empty() || executable.is_relative()) {
        // argv[0] found through PATH (or relative to a directory we may have left): ask the kernel.
        const fs::path self = fs::read_symlink("/proc/self/exe", ec);
        if (!ec) executable = self;
    }
    if (executable.is_relative()) executable = fs::absolute(executable, ec);
    // Resolve symlinks so that a linked binary finds the plugins of its real installation.
    const fs::path resolved = fs::weakly_canonical(executable, ec);
    if (!ec) executable = resolved;

    std::vector<std::string> directories{
        (executable.parent_path() / ".." / "lib" / "flexloc" / "plugins").lexically_normal().string()};
    if (const char* extra = std::getenv("FLEXLOC_PLUGIN_PATH")) {
        const std::string list(extra);
        std::size_t begin = 0;
        while (begin <= list.size()) {
            const std::size_t end = std::min(list.find(':', begin), list.size());
            if (end > begin) directories.push_back(list.substr(begin, end - begin));
            begin = end + 1;
        }
    }
    return directories;
}

PluginHost::PluginHost(const std::vector<std::string>& directories, LibraryLifetime lifetime)
    : directories_(directories), lifetime_(lifetime) {
    std::set<std::string> seen;  // canonical paths: a directory listed twice loads its libraries once
    for (const auto& directory : directories_) {
        std::error_code ec;
        if (!fs::exists(directory, ec)) continue;  // e.g. an install without plugins: not an error
        std::vector<std::string> libraries;
        for (fs::directory_iterator it(directory, ec), end; !ec && it != end; it.increment(ec)) {
            std::error_code file_ec;
            if (it->path().extension() == ".so" && it->is_regular_file(file_ec)) libraries.push_back(it->path());
        }
        if (ec) {
            failures_.push_back({directory, "opendir", ec.message()});
            continue;
        }
        std::sort(libraries.begin(), libraries.end());
        for (const auto& library : libraries) {
            std::error_code canonical_ec;
            const std::string canonical = fs::canonical(library, canonical_ec).string();
            if (!seen.insert(canonical_ec ? library : canonical).second) continue;
            load_library(library);
        }
    }
}

PluginHost::~PluginHost() = default;
PluginHost::PluginHost(PluginHost&&) noexcept = default;
PluginHost& PluginHost::operator=(PluginHost&&) noexcept = default;

void PluginHost::load_library(const std::string& path) {
    // The file is read before it is loaded: its ELF layout against its size (a truncated library
    // would be mapped past its end and kill the process with SIGBUS in dlopen), then its ABI tag,
    // so no code of a mismatched library runs (dlopen would run its static constructors).
    const AbiTagRead abi = read_abi_tag(path);
    if (abi.status == AbiTagRead::Status::not_loadable) return failures_.push_back({path, "elf", abi.detail});
    if (abi.status == AbiTagRead::Status::no_tag) {
        failures_.push_back({path, "flexloc_abi_tag",
                             fmt::format("not a flexloc plugin: {} (FLEXLOC_PLUGIN puts the ABI tag there; a plugin "
                                         "built for an SDK before 2 must be rebuilt)",
                                         abi.detail)});
        return;
    }
    if (const auto differences = abi_differences(abi.tag, host_abi_tag()); !differences.empty()) {
        failures_.push_back({path, "flexloc_abi_tag", describe_abi_mismatch(differences)});
        return;
    }

    auto library = std::make_shared<boost::dll::shared_library>();
    boost::dll::fs::error_code ec;
    ::dlerror();  // clear any stale message so the one we read belongs to this library
    // rtld_now: unresolved symbols fail here, with dlerror text, rather than abort a later call.
    auto mode = boost::dll::load_mode::rtld_now | boost::dll::load_mode::rtld_local;
    // Boost.DLL has no flag for RTLD_NODELETE; it passes the native bits through to dlopen.
    if (lifetime_ == LibraryLifetime::process) mode = mode | static_cast<boost::dll::load_mode::type>(RTLD_NODELETE);
    library->load(path, mode, ec);
    if (ec) {
        failures_.push_back({path, "dlopen", last_dl_error(ec.message())});
        return;
    }

    if (!library->has("flexloc_plugin")) {
        failures_.push_back({path, "flexloc_plugin", last_dl_error("symbol not found")});
        return;
    }
    const PluginDescriptor* descriptor = nullptr;
    try {
        descriptor = library->get<const PluginDescriptor*()>("flexloc_plugin")();
    } catch (const std::exception& e) {
        failures_.push_back({path, "flexloc_plugin", fmt::format("the descriptor threw: {}", e.what())});
        return;
    } catch (...) {
        failures_.push_back({path, "flexloc_plugin", "the descriptor threw a non-standard exception"});
        return;
    }
    if (!descriptor) {
        failures_.push_back({path, "flexloc_plugin", "returned no descriptor"});
        return;
    }
    const PluginInfo& info = descriptor->info;
    if (info.name.empty()) {
        failures_.push_back({path, "flexloc_plugin", "the descriptor has an empty plugin name"});
        return;
    }
    if (!has_factory(*descriptor, info.kind)) {
        failures_.push_back({path, "flexloc_plugin",
                             fmt::format("{} plugin '{}' does not set {}", to_string(info.kind), info.name,
                                         factory_name(info.kind))});
        return;
    }
    const auto key = std::make_pair(info.kind, info.name);
    if (auto existing = plugins_.find(key); existing != plugins_.end()) {
        failures_.push_back({path, "flexloc_plugin",
                             fmt::format("duplicate plugin: a {} plugin named '{}' is already loaded from {}",
                                         to_string(info.kind), info.name, existing->second.path)});
        return;
    }
    plugins_.emplace(key, LoadedPlugin{std::move(library), descriptor, path});
}

std::vector<PluginInfo> PluginHost::plugins() const {
    std::vector<PluginInfo> out;
    out.reserve(plugins_.size());
    for (const auto& [key, plugin] : plugins_) out.push_back(plugin.descriptor->info);  // map order: kind, name
    return out;
}

const PluginHost::LoadedPlugin& PluginHost::loaded(const std::string& name, PluginKind kind) const {
    if (auto found = plugins_.find({kind, name}); found != plugins_.end()) return found->second;

    std::vector<std::string> available, other_kinds;
    for (const auto& [key, plugin] : plugins_) {
        if (key.first == kind) available.push_back(key.second);
        if (key.second == name) other_kinds.push_back(to_string(key.first));
    }
    std::string message = fmt::format("no {} plugin named '{}'; available: {}", to_string(kind), name,
                                      available.empty() ? std::string("none") : fmt::format("{}", fmt::join(available, ", ")));
    if (const std::string suggestion = closest_match(name, available); !suggestion.empty())
        message += fmt::format(" (did you mean '{}'?)", suggestion);
    if (!other_kinds.empty())
        message += fmt::format(" ('{}' is a {} plugin)", name, fmt::join(other_kinds, "/"));
    if (!failures_.empty()) {
        message += fmt::format("; {} {} failed to load:", failures_.size(),
                               failures_.size() == 1 ? "library" : "libraries");
        for (const auto& failure : failures_)
            message += fmt::format(" {} ({}): {};", failure.path, failure.symbol, failure.reason);
        message.pop_back();
    }
    if (directories_.empty())
        message += "; no plugin directories were searched";
    else
        message += fmt::format("; searched {}", fmt::join(directories_, ":"));
    throw PluginError(message);
}

const PluginDescriptor& PluginHost::find(const std::string& name, PluginKind kind) const {
    return *loaded(name, kind).descriptor;
}

const std::string& PluginHost::library_path(const std::string& name, PluginKind kind) const {
    return loaded(name, kind).path;
}

std::shared_ptr<StructureModel> PluginHost::create_structure(const std::string& name,
                                                             const StructureSetup& setup) const {
    const LoadedPlugin& plugin = loaded(name, PluginKind::structure);
    return keep_library_loaded(plugin.descriptor->create_structure(setup), plugin.library, name);
}

std::shared_ptr<ControllerObjective> PluginHost::create_controller(const std::string& name,
                                                                   const ParameterSet& parameters) const {
    const LoadedPlugin& plugin = loaded(name, PluginKind::controller);
    return keep_library_loaded(plugin.descriptor->create_controller(parameters), plugin.library, name);
}

std::shared_ptr<Optimizer> PluginHost::create_optimizer(const std::string& name,
                                                        const ParameterSet& parameters) const {
    const LoadedPlugin& plugin = loaded(name, PluginKind::optimizer);
    return keep_library_loaded(plugin.descriptor->create_optimizer(parameters), plugin.library, name);
}

std::shared_ptr<ConstraintSet> PluginHost::create_constraints(const std::string& name,
                                                              const ConstraintSetup& setup) const {
    const LoadedPlugin& plugin = loaded(name, PluginKind::constraints);
    return keep_library_loaded(plugin.descriptor->create_constraints(setup), plugin.library, name);
}

std::shared_ptr<Weighting> PluginHost::create_weighting(const std::string& name, const WeightingSetup& setup) const {
    const LoadedPlugin& plugin = loaded(name, PluginKind::weighting);
    return keep_library_loaded(plugin.descriptor->create_weighting(setup), plugin.library, name);
}

}  // namespace flexloc::engine
