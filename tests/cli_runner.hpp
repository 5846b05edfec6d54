// Runs the flexloc CLI from end-to-end tests and captures its output and exit code.
#pragma once

#include <nlohmann/json.hpp>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <sys/wait.h>

namespace flexloc::e2e {

struct CliResult {
    int exit_code = -1;
    std::string out;  ///< stdout
    std::string err;  ///< stderr
    nlohmann::json json() const { return nlohmann::json::parse(out); }
};

/// Runs `flexloc <args>` from the source directory; stderr goes to a temporary file.
inline CliResult run_cli(const std::string& args) {
    static int counter = 0;
    const std::string err_file = std::string(FLEXLOC_BINARY_DIR) + "/tests/cli_stderr_" + std::to_string(::getpid()) + "_" +
                                 std::to_string(counter++) + ".txt";
    const std::string cmd = std::string("cd '") + FLEXLOC_SOURCE_DIR + "' && '" + FLEXLOC_CLI + "' " + args + " 2>'" + err_file + "'";
    CliResult r;
    FILE* pipe = ::popen(cmd.c_str(), "r");
    if (!pipe) throw std::runtime_error("popen failed");
    std::array<char, 4096> buf{};
    size_t n = 0;
    while ((n = std::fread(buf.data(), 1, buf.size(), pipe)) > 0) r.out.append(buf.data(), n);
    const int status = ::pclose(pipe);
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    if (FILE* f = std::fopen(err_file.c_str(), "r")) {
        while ((n = std::fread(buf.data(), 1, buf.size(), f)) > 0) r.err.append(buf.data(), n);
        std::fclose(f);
        std::remove(err_file.c_str());
    }
    return r;
}

/// An empty output directory FLEXLOC_BINARY_DIR/tests/<group>/<name> for one test (removed if it
/// exists; its parent is created, the directory itself is left to the command under test).
inline std::filesystem::path fresh_dir(const std::string& group, const std::string& name) {
    const std::filesystem::path dir = std::filesystem::path(FLEXLOC_BINARY_DIR) / "tests" / group / name;
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir.parent_path());
    return dir;
}

/// A whole file as text ("" when it cannot be read).
inline std::string read_text(const std::filesystem::path& path) {
    std::ifstream in(path, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

}  // namespace flexloc::e2e
