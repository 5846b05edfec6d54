#include "engine/files.hpp"

#include "flexloc/errors.hpp"

#include <fmt/chrono.h>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <fcntl.h>
#include <fstream>
#include <iterator>
#include <unistd.h>

namespace flexloc::engine {

namespace fs = std::filesystem;

namespace {

[[noreturn]] void throw_write_error(const fs::path& path, int error, const std::string& detail = "") {
    throw Error(fmt::format("cannot write {}: {}{}", path.string(), std::strerror(error), detail));
}

int open_for_writing(const fs::path& path) {
    const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
    if (fd < 0) throw_write_error(path, errno);
    return fd;
}

// 0 when all of `text` went to `fd`, else the errno of the failed write.
int write_fully(int fd, std::string_view text) {
    std::size_t done = 0;
    while (done < text.size()) {
        const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
        if (n < 0) {
            if (errno == EINTR) continue;
            return errno;
        }
        if (n == 0) return EIO;  // a regular file returns 0 only for an empty request
        done += static_cast<std::size_t>(n);
    }
    return 0;
}

}  // namespace

void write_all(int fd, std::string_view text, const fs::path& path) {
    if (const int error = write_fully(fd, text)) throw_write_error(path, error);
}

void write_text_atomic(const fs::path& path, const std::string& text) {
    const fs::path tmp = path.string() + ".tmp";
    const int fd = open_for_writing(tmp);
    int error = write_fully(fd, text);
    // Some file systems (NFS, quotas) report a failed write only when the file is closed.
    if (::close(fd) != 0 && error == 0) error = errno;
    if (error == 0 && ::rename(tmp.c_str(), path.c_str()) != 0) {
        error = errno;
        ::unlink(tmp.c_str());
        throw Error(fmt::format("cannot rename {} to {}: {} (the temporary file was removed)", tmp.string(),
                                path.string(), std::strerror(error)));
    }
    if (error != 0) {
        ::unlink(tmp.c_str());
        throw_write_error(path, error, fmt::format(" (the partial {} was removed)", tmp.filename().string()));
    }
}

void copy_file_atomic(const fs::path& from, const fs::path& to) {
    std::ifstream in(from, std::ios::binary);
    if (!in) throw Error(fmt::format("cannot read {}: {}", from.string(), std::strerror(errno)));
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (in.bad()) throw Error(fmt::format("cannot read {}: {}", from.string(), std::strerror(errno)));
    write_text_atomic(to, text);
}

LineWriter::LineWriter(fs::path path) : path_(std::move(path)), fd_(open_for_writing(path_)) {}

LineWriter::~LineWriter() {
    if (fd_ >= 0) ::close(fd_);
}

void LineWriter::write_line(const std::string& line) {
    if (fd_ < 0) throw Error(fmt::format("cannot write {}: the file was closed", path_.string()));
    write_all(fd_, line + '\n', path_);
}

void LineWriter::close() {
    if (fd_ < 0) return;
    const int fd = fd_;
    fd_ = -1;
    if (::close(fd) != 0) throw_write_error(path_, errno);
}

std::uint64_t content_hash(std::string_view text) {
    std::uint64_t h = 1469598103934665603ull;
    for (unsigned char ch : text) {
        h ^= ch;
        h *= 1099511628211ull;
    }
    return h;
}

namespace {

std::string utc_now() {
    return fmt::format("{:%Y-%m-%dT%H:%M:%SZ}",
                       std::chrono::time_point_cast<std::chrono::seconds>(std::chrono::system_clock::now()));
}

nlohmann::json status_json(const ResultStatus& s) {
    nlohmann::json j{{"state", s.state}, {"command", s.command}, {"config_hash", s.config_hash}, {"started", s.started}};
    if (!s.finished.empty()) j["finished"] = s.finished;
    if (!s.message.empty()) j["message"] = s.message;
    return j;
}

void write_status(const fs::path& dir, const ResultStatus& s) {
    write_text_atomic(dir / kResultStatusFile, status_json(s).dump(2) + "\n");
}

}  // namespace

ResultDirectory::ResultDirectory(fs::path dir, const std::string& command, const std::string& resolved_config)
    : dir_(std::move(dir)) {
    fs::create_directories(dir_);
    status_.state = "running";
    status_.command = command;
    status_.config_hash = fmt::format("{:016x}", content_hash(resolved_config));
    status_.started = utc_now();
    write_status(dir_, status_);
}

void ResultDirectory::complete() {
    status_.state = "complete";
    status_.finished = utc_now();
    write_status(dir_, status_);
    complete_ = true;
}

ResultDirectory::~ResultDirectory() {
    if (complete_) return;
    try {
        status_.state = "failed";
        status_.message = "an error ended the command before it finished (it printed the error)";
        status_.finished = utc_now();
        write_status(dir_, status_);
    } catch (...) {
        // the directory then still says "running", which is also not complete
    }
}

std::optional<ResultStatus> read_result_status(const fs::path& dir) {
    const fs::path path = dir / kResultStatusFile;
    std::error_code ec;
    if (!fs::exists(path, ec)) return std::nullopt;
    std::ifstream in(path, std::ios::binary);
    if (!in) throw Error(fmt::format("cannot read {}: {}", path.string(), std::strerror(errno)));
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
    const auto field = [&](const char* key) {
        return j.is_object() && j.contains(key) && j[key].is_string() ? j[key].get<std::string>() : std::string();
    };
    ResultStatus s{field("state"), field("command"), field("config_hash"), field("message"), field("started"),
                   field("finished")};
    if (s.state != "running" && s.state != "failed" && s.state != "complete")
        throw Error(fmt::format("{} is not a flexloc result status (no state running, failed or complete): the file "
                                "was edited or damaged; run the command again",
                                path.string()));
    return s;
}

ResultDirectoryCheck check_result_directory(const fs::path& dir) {
    ResultDirectoryCheck check;
    const std::optional<ResultStatus> status = read_result_status(dir);
    if (!status) {
        check.problem = fmt::format("{} has no {} (an older flexloc wrote it): whether its results are complete and "
                                    "belong to its config.toml cannot be told",
                                    dir.string(), kResultStatusFile);
        return check;
    }
    check.has_status = true;
    if (status->state == "running") {
        check.problem = fmt::format("{} is incomplete: the flexloc {} that began writing it at {} has not finished (it was "
                                    "killed, or is still running), so its files may mix results of two configs",
                                    dir.string(), status->command, status->started);
        return check;
    }
    if (status->state == "failed") {
        check.problem = fmt::format("{} is incomplete: the flexloc {} that began writing it at {} failed at {}: {}",
                                    dir.string(), status->command, status->started, status->finished, status->message);
        return check;
    }
    const fs::path config = dir / "config.toml";
    std::ifstream in(config, std::ios::binary);
    if (in) {
        const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        const std::string hash = fmt::format("{:016x}", content_hash(text));
        if (hash != status->config_hash) {
            check.problem = fmt::format("{} is stale: its config.toml (hash {}) is not the config its results were computed "
                                        "from (hash {} in {}); the file was edited or replaced",
                                        dir.string(), hash, status->config_hash, kResultStatusFile);
            return check;
        }
    }
    check.complete = true;
    return check;
}

}  // namespace flexloc::engine
