#include "cli/child_run.hpp"

#include <fmt/format.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace flexloc::cli {

namespace fs = std::filesystem;
using nlohmann::json;

std::string shell_quote(const std::string& s) {
    std::string q = "'";
    for (char ch : s) q += ch == '\'' ? std::string("'\\''") : std::string(1, ch);
    return q + "'";
}

json run_in_child(const std::string& executable, const std::string& config, const std::vector<std::string>& args,
                  const std::string& run_dir, bool plots) {
    fs::create_directories(run_dir);
    const fs::path log = fs::path(run_dir) / "run.log";
    std::string cmd = fmt::format("{} run {}", shell_quote(executable), shell_quote(config));
    for (const std::string& a : args) cmd += fmt::format(" {}", shell_quote(a));
    cmd += fmt::format(" -o {} --json{} > /dev/null 2> {}", shell_quote(run_dir), plots ? "" : " --no-plots", shell_quote(log.string()));
    const int status = std::system(cmd.c_str());
    json row;
    std::ifstream in(fs::path(run_dir) / "result.json");
    if (status == 0 && in) {
        const json r = json::parse(in);
        for (const char* key : {"x0", "x", "J0", "J", "iterations", "converged", "closed_loop_stable", "f_evals", "g_evals",
                                "wall_s", "stop_reason", "max_violation", "feasible", "element_counts_unchanged"})
            row[key] = r.value(key, json());
        row["status"] = "ok";
        return row;
    }
    row["status"] = "failed";
    std::ifstream err(log);
    std::stringstream ss;
    ss << err.rdbuf();
    std::string message = ss.str();
    while (!message.empty() && message.back() == '\n') message.pop_back();
    const size_t last = message.rfind('\n');
    row["message"] = last == std::string::npos ? message : message.substr(last + 1);
    return row;
}

}  // namespace flexloc::cli
