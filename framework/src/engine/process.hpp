// Process-wide settings for flexloc's numerics, applied once at start-up by the CLI and the
// benchmarks (so that both measure the same thing).
#pragma once

#include <string>
#include <vector>

namespace flexloc::engine {

/// - OpenBLAS on one thread: flexloc's dense matrices are small (tens to hundreds of states);
///   parallelism belongs to sweeps and multi-starts.
/// - glibc malloc keeps freed blocks of up to 32 MiB in the heap instead of returning them to the
///   kernel: an evaluation frees and reallocates the same few-hundred-kB matrices hundreds of
///   times (measured gain: docs/numerics.md).
void tune_process();

/// How a program started by run_program ended.
struct ProgramExit {
    bool started = false;  ///< false: it could not be started (`error` says why)
    int exit_code = -1;    ///< its exit status; -1 when it did not exit normally
    int signal = 0;        ///< the signal that ended it, 0 when none
    std::string error;     ///< why it could not be started (strerror text)
    bool ok() const { return started && exit_code == 0; }
};

/// Runs `argv[0]` (looked up in PATH when it holds no '/') with the arguments `argv` and no
/// shell, with this process' environment, stdout and stderr, and waits for it. Thread-safe.
ProgramExit run_program(const std::vector<std::string>& argv);

}  // namespace flexloc::engine
