// flexloc engine: what a long evaluation is doing (issue 14 item 6). Every stage of loading and
// evaluating a case (building the structure, the modal analysis, the controller design) runs
// inside a StageWatch; when reporting is on (the CLI's single-case commands), a watcher thread
// prints a stage that has run for `first_after` seconds, again every `every` seconds while it
// runs, and the time it took when it ends - so a slow model is never silent, and the user sees
// which stage to make smaller. Off (the default: library use, sweeps, the Python module), a
// StageWatch costs one relaxed atomic load.
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>

namespace flexloc::engine {

struct StageReporting {
    std::FILE* out = nullptr;  ///< nullptr: off
    double first_after = 2.0;  ///< seconds a stage runs before it is reported
    double every = 5.0;        ///< seconds between reports of the same stage
};

/// Turns reporting on (out != nullptr) or off, for every thread of the process.
void report_long_stages(const StageReporting& reporting);

/// Registers a stage for as long as it lives (RAII; thread-safe, stages of several threads are
/// reported each on its own line).
class StageWatch {
public:
    explicit StageWatch(const std::string& stage);
    ~StageWatch();
    StageWatch(const StageWatch&) = delete;
    StageWatch& operator=(const StageWatch&) = delete;

private:
    std::uint64_t id_ = 0;  ///< 0: reporting was off when the stage began
};

}  // namespace flexloc::engine
