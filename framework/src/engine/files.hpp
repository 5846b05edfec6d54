// flexloc engine: the one place result files are written. Every result file (config.toml,
// history.csv, result.json, sweep/compare/study/multi-start tables, the sweep journal) goes
// through these writers, so checks on writing (errors, completion markers) live in one unit.
//
// Every write and close is checked: a failure is an Error naming the file and the system's
// reason (errno text, e.g. "No space left on device"), and a temporary file is removed.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

namespace flexloc::engine {

/// Writes `text` to `path` through a temporary file in the same directory and a rename, so a
/// reader never sees half a file. Throws Error naming the file and the reason when it cannot be
/// written; the temporary file is then removed and an existing `path` is left as it was.
/// Distinct paths may be written from several threads at once.
void write_text_atomic(const std::filesystem::path& path, const std::string& text);

/// Copies `from` to `to` as write_text_atomic writes (a reader of `to` never sees half of it).
void copy_file_atomic(const std::filesystem::path& from, const std::filesystem::path& to);

/// Writes all of `text` to the open descriptor `fd` of the file `path`, retrying short writes
/// and EINTR; Error "cannot write PATH: <reason>" on failure.
void write_all(int fd, std::string_view text, const std::filesystem::path& path);

/// A text file written line by line while a computation runs (history.csv): every line goes to
/// the file at once (one write), so an interrupted run leaves each finished line in the file.
/// Not thread-safe.
class LineWriter {
public:
    /// Creates or truncates `path`; Error naming it and the reason when it cannot be opened.
    explicit LineWriter(std::filesystem::path path);
    ~LineWriter();
    LineWriter(const LineWriter&) = delete;
    LineWriter& operator=(const LineWriter&) = delete;
    /// Appends `line` and a newline; Error naming the file and the reason on failure.
    void write_line(const std::string& line);
    /// Closes the file, checking the close; Error on failure. The destructor closes unchecked.
    void close();
    const std::filesystem::path& path() const { return path_; }

private:
    std::filesystem::path path_;
    int fd_ = -1;
};

/// A stable 64-bit hash of a text (FNV-1a; std::hash may differ between builds), for the
/// identities recorded in result directories.
std::uint64_t content_hash(std::string_view text);

/// What a result directory's DIR/status.json says: which command writes or wrote it, the hash
/// of the config its results belong to (content_hash of the resolved config.toml, as 16 hex
/// digits) and whether it finished.
struct ResultStatus {
    std::string state;        ///< "running" (being written, or killed), "failed" or "complete"
    std::string command;      ///< "run", "sweep", "compare", ...
    std::string config_hash;  ///< 16 hex digits
    std::string message;      ///< why it failed ("failed" only)
    std::string started;      ///< UTC time the command began writing the directory
    std::string finished;     ///< UTC time it finished or failed (empty while running)
};

/// The status.json name inside a result directory.
inline constexpr const char* kResultStatusFile = "status.json";

/// The status file of a result directory while a command writes it. The constructor says
/// "running" (DIR created if missing) before the command writes its first result file, so a
/// command that is killed leaves a directory that says it is not complete, even beside complete
/// files of an earlier command; complete() says "complete" once the last result file is in place;
/// destroyed without complete() (an error ended the command) it says "failed".
class ResultDirectory {
public:
    ResultDirectory(std::filesystem::path dir, const std::string& command, const std::string& resolved_config);
    ~ResultDirectory();
    ResultDirectory(const ResultDirectory&) = delete;
    ResultDirectory& operator=(const ResultDirectory&) = delete;
    void complete();
    const std::filesystem::path& dir() const { return dir_; }

private:
    std::filesystem::path dir_;
    ResultStatus status_;
    bool complete_ = false;
};

/// The status of `dir`; nullopt when it has no status.json (written by an older flexloc, or not
/// a result directory). Error when the file cannot be read or is not a status.
std::optional<ResultStatus> read_result_status(const std::filesystem::path& dir);

/// Whether the files in a result directory are one complete set belonging to its config.toml.
struct ResultDirectoryCheck {
    bool has_status = false;  ///< false: no status.json (an older flexloc wrote it): cannot tell
    bool complete = false;    ///< status "complete" and config.toml the config it names
    std::string problem;      ///< why not complete, for a message (empty when complete)
};

/// Reads `dir`'s status.json and compares its config hash with `dir`/config.toml.
ResultDirectoryCheck check_result_directory(const std::filesystem::path& dir);

}  // namespace flexloc::engine
