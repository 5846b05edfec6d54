// flexloc export: the state-space export of one design point (engine/export.hpp) as a MAT file
// (MATLAB/Octave `load`, SciPy `loadmat`) or JSON.
#include "cli/export_command.hpp"

#include "flexloc/engine/config.hpp"
#include "flexloc/engine/export.hpp"
#include "flexloc/engine/pipeline.hpp"
#include "flexloc/engine/plugin_host.hpp"

#include <fmt/format.h>

#include <cstdio>
#include <filesystem>

namespace flexloc::cli {

void register_export_command(CLI::App& app, Options& opt, ExportOptions& eopt) {
    CLI::App* cmd = app.add_subcommand("export", "plants, controller, closed loop, J and gradient at one design point "
                                                 "as a .mat (MATLAB/Octave/SciPy) or .json file");
    cmd->add_option("config", opt.config, "case file (TOML)")->required();
    cmd->add_option("--set", opt.overrides, "override a config value, e.g. controller.alpha=30 (repeatable)");
    cmd->add_option("--x", opt.x, "design point v1,v2,... instead of the config's start point");
    cmd->add_option("-o,--output", opt.output, "FILE.mat or FILE.json")->required();
    cmd->add_flag("--derivatives", eopt.derivatives, "add the derivatives dA/dx_k, ... of the modal and generalized plants");
    eopt.command = cmd;
}

std::optional<int> dispatch_export_command(const Options& opt, const ExportOptions& eopt) {
    if (!eopt.command || !eopt.command->parsed()) return std::nullopt;
    return cmd_export(opt, eopt);
}

int cmd_export(const Options& opt, const ExportOptions& eopt) {
    const std::string ext = std::filesystem::path(opt.output).extension().string();
    if (ext != ".mat" && ext != ".json") {
        fmt::print(stderr, "flexloc: export -o {}: the file name must end in .mat (MATLAB/Octave/SciPy) or .json\n", opt.output);
        return kExitUsage;
    }
    if (ext == ".mat" && !engine::mat_export_available()) {
        fmt::print(stderr, "flexloc: export -o {}: this flexloc was built without matio (Debian libmatio-dev); "
                           "write .json or rebuild with libmatio-dev installed\n", opt.output);
        return kExitUsage;
    }
    const engine::PluginHost host(engine::PluginHost::default_directories(opt.executable));
    engine::Config config = engine::Config::load(opt.config);
    for (const std::string& o : opt.overrides) config.apply_override(o);
    const engine::Case c = engine::load_case(config, host);
    const Vec x = opt.x.empty() ? c.x0 : c.parse_design(opt.x);
    engine::ExportValue tree = engine::export_case(c, x, eopt.derivatives);
    tree.fields.insert(tree.fields.begin() + 1, engine::ExportField{"config", engine::export_text(opt.config)});
    engine::write_export(tree, opt.output);
    fmt::print("wrote {} (J = {:.9g})\n", opt.output, tree.at("J").scalar);
    return 0;
}

}  // namespace flexloc::cli
