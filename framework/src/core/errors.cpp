#include "flexloc/errors.hpp"
#include "flexloc/plugin.hpp"

#include <fmt/format.h>

namespace flexloc {

namespace {
std::string format_config_error(const SourceLocation& where, const std::string& key, const std::string& problem,
                                const std::string& fix) {
    std::string place = where.file.empty() ? std::string("<config>") : where.file;
    if (where.line > 0) place += fmt::format(":{}", where.line);
    std::string text = fmt::format("{}: {}: {}", place, key, problem);
    if (!fix.empty()) text += fmt::format(" (fix: {})", fix);
    return text;
}
}  // namespace

ConfigError::ConfigError(SourceLocation where, std::string key, std::string problem, std::string fix)
    : Error(format_config_error(where, key, problem, fix)),
      where_(std::move(where)),
      key_(std::move(key)),
      problem_(std::move(problem)),
      fix_(std::move(fix)) {}

const char* to_string(PluginKind kind) {
    switch (kind) {
        case PluginKind::structure: return "structure";
        case PluginKind::controller: return "controller";
        case PluginKind::optimizer: return "optimizer";
        case PluginKind::constraints: return "constraints";
        case PluginKind::weighting: return "weighting";
    }
    return "unknown";
}

}  // namespace flexloc
