// Runs the flexloc CLI from end-to-end tests and captures its output and exit code.
#pragma once

#include "engine/cluster.hpp"

#include <nlohmann/json.hpp>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>
#include <sys/wait.h>

namespace flexloc::e2e {

struct CliResult {
    int exit_code = -1;
    std::string out;  ///< stdout
    std::string err;  ///< stderr
    nlohmann::json json() const { return nlohmann::json::parse(out); }
};

/// Runs `flexloc <args>` from the source directory; stderr goes to a temporary file.
/// `shell_prefix` (e.g. "ulimit -v 4000000 && ") runs in the same shell first.
inline CliResult run_cli(const std::string& args, const std::string& shell_prefix = "") {
    static int counter = 0;
    const std::string err_file = std::string(FLEXLOC_BINARY_DIR) + "/tests/cli_stderr_" + std::to_string(::getpid()) + "_" +
                                 std::to_string(counter++) + ".txt";
    const std::string cmd = shell_prefix + "cd '" + FLEXLOC_SOURCE_DIR + "' && '" + FLEXLOC_CLI + "' " + args + " 2>'" + err_file + "'";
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

/// The values of column `label` of table `key` in the "tables" of `eval --tables --json`
/// ({"<key>": {"columns": [...], "values": [[row], ...]}}); std::runtime_error when either is missing.
inline std::vector<double> table_column(const nlohmann::json& tables, const std::string& key, const std::string& label) {
    if (!tables.contains(key)) throw std::runtime_error("no table '" + key + "' in " + tables.dump());
    const nlohmann::json& t = tables.at(key);
    const std::vector<std::string> columns = t.at("columns");
    for (size_t j = 0; j < columns.size(); ++j) {
        if (columns[j] != label) continue;
        std::vector<double> out;
        for (const auto& row : t.at("values")) out.push_back(row.at(j).get<double>());
        return out;
    }
    throw std::runtime_error("table '" + key + "' has no column '" + label + "': " + t.at("columns").dump());
}

/// An empty output directory FLEXLOC_BINARY_DIR/tests/<group>/<name> for one test (removed if it
/// exists; its parent is created, the directory itself is left to the command under test).
inline std::filesystem::path fresh_dir(const std::string& group, const std::string& name) {
    const std::filesystem::path dir = std::filesystem::path(FLEXLOC_BINARY_DIR) / "tests" / group / name;
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir.parent_path());
    return dir;
}

/// True when this flexloc was built with MPI and mpirun is on PATH.
inline bool have_mpirun() {
    return engine::built_with_mpi() && std::system("command -v mpirun > /dev/null 2>&1") == 0;
}

/// Runs `mpirun -np RANKS flexloc <args>` from the source directory, stdout and stderr into
/// `log`; returns the exit code.
inline int run_cli_mpi(int ranks, const std::string& args, const std::filesystem::path& log) {
    const std::string cmd = std::string("cd '") + FLEXLOC_SOURCE_DIR + "' && mpirun --allow-run-as-root --oversubscribe -np " +
                            std::to_string(ranks) + " '" + FLEXLOC_CLI + "' " + args + " > '" + log.string() + "' 2>&1";
    const int status = std::system(cmd.c_str());
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

/// The same command three ways: `ARGS DIR/serial --jobs 1`, `ARGS DIR/threads --jobs 2` and, when
/// mpirun is there, `mpirun -np 2 ... ARGS DIR/mpi --jobs 1` (ARGS ends in "-o "). Returns the
/// output directories, serial first; a failed command is an empty list, its output in `error`.
inline std::vector<std::filesystem::path> run_serial_threaded_mpi(const std::string& args, const std::filesystem::path& dir,
                                                                  std::string& error) {
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    std::vector<std::filesystem::path> dirs = {dir / "serial", dir / "threads"};
    for (const auto& [out, jobs] : {std::pair{dirs[0], "1"}, std::pair{dirs[1], "2"}}) {
        const CliResult r = run_cli(args + out.string() + " --jobs " + jobs);
        if (r.exit_code != 0) {
            error = out.string() + ": " + r.err;
            return {};
        }
    }
    if (!have_mpirun()) return dirs;
    dirs.push_back(dir / "mpi");
    const std::filesystem::path log = dir / "mpi.log";
    if (run_cli_mpi(2, args + dirs[2].string() + " --jobs 1", log) != 0) {
        std::ifstream in(log);
        std::stringstream text;
        text << in.rdbuf();
        error = "mpirun: " + text.str();
        return {};
    }
    return dirs;
}

/// `j` without the members named `keys`, at every depth: e.g. wall times and paths of output
/// directories, the only parts of a result that may differ between serial and parallel runs.
inline nlohmann::json without_keys(nlohmann::json j, const std::vector<std::string>& keys) {
    if (j.is_object())
        for (const std::string& k : keys) j.erase(k);
    if (j.is_structured())
        for (auto it = j.begin(); it != j.end(); ++it) *it = without_keys(*it, keys);
    return j;
}

/// CSV text with the field of column `column` emptied in every row (the columns before it must
/// not be quoted fields holding commas).
inline std::string without_column(const std::string& csv, const std::string& column) {
    std::stringstream in(csv);
    std::string line, out;
    int index = -1;
    while (std::getline(in, line)) {
        if (index < 0) {
            std::stringstream header(line);
            std::string name;
            for (int k = 0; std::getline(header, name, ','); ++k)
                if (name == column) index = k;
            if (index < 0) throw std::runtime_error("no column " + column);
            out += line + "\n";
            continue;
        }
        size_t start = 0;
        for (int k = 0; k < index; ++k) start = line.find(',', start) + 1;
        const size_t end = line.find(',', start);
        out += line.substr(0, start) + (end == std::string::npos ? "" : line.substr(end)) + "\n";
    }
    return out;
}

/// A whole file as text ("" when it cannot be read).
inline std::string read_text(const std::filesystem::path& path) {
    std::ifstream in(path, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

}  // namespace flexloc::e2e
