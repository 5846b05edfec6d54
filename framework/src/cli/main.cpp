// flexloc command line: plugins, validate, eval, run, check-gradient, modes, compare.
#include "cli/commands.hpp"
#include "cli/export_command.hpp"
#include "cli/studies.hpp"
#include "engine/process.hpp"
#include "engine/stage_watch.hpp"
#include "flexloc/engine/provenance.hpp"

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

namespace {

// The first option of the chosen command given an empty value (--x "", -o ""): such a value
// would otherwise read as "not given" and be silently ignored.
const CLI::Option* option_with_empty_value(const CLI::App& app) {
    for (const CLI::App* command : app.get_subcommands()) {
        for (const CLI::Option* option : command->get_options())
            if (option->get_type_size_min() > 0)
                for (const std::string& value : option->results())
                    if (value.empty()) return option;
        if (const CLI::Option* nested = option_with_empty_value(*command)) return nested;
    }
    return nullptr;
}

int run_command_line(int argc, char** argv) {
    using namespace flexloc::cli;
    flexloc::engine::tune_process();  // one OpenBLAS thread, malloc keeps large blocks
    CLI::App app{"flexloc: closed-loop actuator/sensor placement on flexible structures"};
    app.require_subcommand(1);
    app.set_version_flag("--version", flexloc::engine::version_text(), "print version, commit, ABI tag and compiler, then exit");

    Options opt;
    opt.executable = argv[0];
    auto add_case_options = [&](CLI::App* cmd, bool with_x) {
        cmd->add_option("config", opt.config, "case file (TOML)")->required();
        cmd->add_option("--set", opt.overrides, "override a config value, e.g. controller.alpha=30 (repeatable)");
        if (with_x) cmd->add_option("--x", opt.x, "design point v1,v2,... instead of the config's start point");
        cmd->add_flag("--json", opt.json, "print one JSON object on stdout");
    };
    CLI::App* plugins = app.add_subcommand("plugins", "list every discovered plugin (or one by name) with its parameters");
    plugins->add_option("name", opt.plugin_name, "show only this plugin");
    plugins->add_flag("--json", opt.json, "print JSON");
    CLI::App* validate = app.add_subcommand("validate", "check a config without running it");
    add_case_options(validate, false);
    CLI::App* eval = app.add_subcommand("eval", "evaluate J and its gradient at one design point");
    add_case_options(eval, true);
    eval->add_flag("--tables", opt.tables, "diagonal vs exact Gramians and ARE solutions (Tables 6.3-6.5)");
    CLI::App* run = app.add_subcommand("run", "optimize the actuator/sensor locations");
    add_case_options(run, true);
    run->add_option("-o,--output", opt.output, "output directory (default out/<config name>)");
    const char* search_help = "draw up to N random points inside the bounds (after the config's start) and start from "
                              "the first that satisfies every constraint (see --seed)";
    run->add_option("--start-search", opt.start_search, search_help)->check(CLI::NonNegativeNumber);
    CompareOptions compare_opt;
    CLI::App* compare = app.add_subcommand("compare", "several optimizers on one case from the same start points");
    add_case_options(compare, true);
    compare->add_option("--optimizers", compare_opt.optimizers, "comma-separated, e.g. mfd,ipopt,nlopt:LD_SLSQP,gradient_descent "
                                                                "(nlopt:ALG sets the nlopt algorithm)")->required();
    compare->add_option("--starts", compare_opt.starts, "K start points: the config's (or --x), then random draws inside the bounds")
        ->check(CLI::PositiveNumber);
    compare->add_option("--seed", opt.seed, "seed of the random start points and of every optimizer's `seed` (default 1)");
    compare->add_option("--start-search", opt.start_search, search_help)->check(CLI::NonNegativeNumber);
    compare->add_option("--global", compare_opt.global, "optimizers run once from the first start with the budget "
                                                        "--global-budget, e.g. nlopt:GN_ISRES,nlopt:G_MLSL_LDS");
    compare->add_option("--global-budget", compare_opt.global_budget, "max_evaluations of the --global runs (default: the "
                                                                      "mean total f evaluations of the --optimizers over "
                                                                      "all starts)")->check(CLI::NonNegativeNumber);
    compare->add_option("--reach-tolerance", compare_opt.reach_tolerance, "a run reaches the best J found when J <= "
                                                                          "J_best (1 + tol) (default 1e-3; summary.csv)")
        ->check(CLI::NonNegativeNumber);
    compare->add_option("-o,--output", opt.output, "output directory (default out/<config name>-compare)");
    compare->add_flag("-q,--quiet", compare_opt.quiet, "no progress output");
    compare->add_flag("--no-plots", compare_opt.no_plots, "skip the J-against-evaluations plot");
    compare->add_option("-j,--jobs", compare_opt.jobs, "runs at once on threads (default 1, so that wall times compare; 0: all "
                                                       "cores); under mpirun, per rank")->check(CLI::NonNegativeNumber);
    CLI::App* check = app.add_subcommand("check-gradient", "analytic gradient against central finite differences");
    add_case_options(check, true);
    check->add_option("--step", opt.step, "initial step of Ridders' extrapolation (default 2e-3 times max(1, |x_i|))");
    check->add_option("--tolerance", opt.tolerance, "largest accepted relative error (default 1e-6)");
    CLI::App* modes = app.add_subcommand("modes", "natural frequencies at a design point");
    add_case_options(modes, true);

    StudyOptions study_opt;
    register_study_commands(app, opt, study_opt);
    ExportOptions export_opt;
    register_export_command(app, opt, export_opt);

    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        return app.exit(e) == 0 ? 0 : kExitUsage;
    }
    if (const CLI::Option* empty = option_with_empty_value(app)) {
        std::fprintf(stderr, "flexloc: %s: the value is empty (give a value, or leave the option out)\n",
                     empty->get_name().c_str());
        return kExitUsage;
    }
    // The single-case commands say what a long stage is doing (a 60 x 60 plate's modal analysis, an
    // H-infinity design of a large plant) instead of staying silent; the studies have their bars.
    if (*validate || *eval || *run || *check || *modes || (export_opt.command && export_opt.command->parsed()))
        flexloc::engine::report_long_stages({stderr, 5.0, 5.0});
    try {
        if (const auto rc = dispatch_study_commands(app, opt, study_opt)) return *rc;
        if (const auto rc = dispatch_export_command(opt, export_opt)) return *rc;
        if (*plugins) return cmd_plugins(opt);
        if (*validate) return cmd_validate(opt);
        if (*eval) return cmd_eval(opt);
        if (*run) return cmd_run(opt);
        if (*check) return cmd_check_gradient(opt);
        if (*modes) return cmd_modes(opt);
        if (*compare) return with_cluster([&] { return cmd_compare(opt, compare_opt); });
    } catch (const std::exception& e) {
        const ErrorReport report = report_error(e);
        std::fprintf(stderr, "flexloc: %s\n", report.message.c_str());
        return report.exit_code;
    }
    return kExitUsage;
}

}  // namespace

int main(int argc, char** argv) {
    const int rc = run_command_line(argc, argv);
    // Output redirected to a full disk or a closed pipe: the tables and JSON printed are not all
    // there, so the command did not do what it said (exit 1, unless it failed already).
    errno = 0;
    if (std::fflush(stdout) != 0 || std::ferror(stdout)) {
        std::fprintf(stderr, "flexloc: error: cannot write to standard output: %s\n",
                     std::strerror(errno ? errno : EIO));
        return rc == 0 ? flexloc::cli::kExitError : rc;
    }
    return rc;
}
