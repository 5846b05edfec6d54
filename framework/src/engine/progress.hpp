// flexloc engine: progress of long commands (sweeps, studies, multi-starts). On a terminal a bar
// with rate and ETA redrawn in place; otherwise (logs, CI, pipes) a plain line every 10 % or
// every 10 s, so a log file stays readable.
#pragma once

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <mutex>
#include <string>

namespace flexloc::engine {

class Progress {
public:
    /// `out` is where progress goes (stderr for commands whose stdout is data); `enabled` false
    /// makes every call a no-op (quiet mode, MPI ranks other than 0).
    Progress(std::string label, std::int64_t total, std::FILE* out = stderr, bool enabled = true);
    /// Sets the number of finished items (thread-safe; `already` counts items done before this
    /// run, e.g. on resume, and does not enter the rate).
    void update(std::int64_t done);
    void start_from(std::int64_t already) { already_ = already; done_ = already; }
    /// Ends the bar with a final line (total time and rate).
    void finish();

    /// "1h02m", "3m05s", "12s": the ETA format.
    static std::string format_duration(double seconds);

private:
    void draw(bool final_line);

    std::string label_;
    std::int64_t total_, done_ = 0, already_ = 0;
    std::FILE* out_;
    bool enabled_, terminal_;
    int last_decile_ = -1;
    std::chrono::steady_clock::time_point start_, last_draw_;
    std::mutex mutex_;
};

}  // namespace flexloc::engine
