// flexloc export (cmd_export.cpp): registered on the CLI app by main.cpp with two calls.
#pragma once

#include "cli/commands.hpp"

#include <CLI/CLI.hpp>

#include <optional>

namespace flexloc::cli {

struct ExportOptions {
    bool derivatives = false;     ///< --derivatives: dA/dx_k, ... of the modal and generalized plants
    CLI::App* command = nullptr;  ///< the subcommand, set by register_export_command
};

void register_export_command(CLI::App& app, Options& opt, ExportOptions& eopt);
/// Runs `export` when it was the parsed command; nullopt otherwise.
std::optional<int> dispatch_export_command(const Options& opt, const ExportOptions& eopt);
int cmd_export(const Options& opt, const ExportOptions& eopt);

}  // namespace flexloc::cli
