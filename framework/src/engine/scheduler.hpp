// flexloc engine: runs independent work items (sweep points, study values, multi-starts) on the
// threads of one process and across MPI ranks. Items are identified by a 64-bit index; each
// item's result is one line of text (no newline), so results travel between ranks as text and
// land in index order whatever the schedule — which is what makes a threaded or distributed
// result byte-identical to the serial one.
#pragma once

#include "engine/cluster.hpp"

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

namespace flexloc::engine {

/// work(worker, index) -> result line; `worker` is in [0, jobs) so each thread can use its own
/// copy of non-thread-safe state (a Case with its plugin objects).
using WorkFunction = std::function<std::string(int worker, std::int64_t index)>;

/// Called with each finished item's result, one call at a time.
using ResultFunction = std::function<void(std::int64_t index, const std::string& line)>;

/// Runs `work` for every index on `jobs` threads (dynamic scheduling: the next free thread takes
/// the next index). `on_item` (may be empty) is called after each item, from the worker thread;
/// `on_result` (may be empty) too, with the result, serialized by a lock. An exception from
/// `work` or `on_result` stops the run and is rethrown here.
std::map<std::int64_t, std::string> run_threads(const std::vector<std::int64_t>& indices, int jobs, const WorkFunction& work,
                                                const std::function<void()>& on_item = {},
                                                const ResultFunction& on_result = {});

/// Seconds of work per round between two gathers across MPI ranks.
inline constexpr double kRoundSeconds = 0.5;

/// Computes every pending item and hands the results to `collect` on rank 0 as they finish, so
/// it can journal them. In one process `collect` gets each item alone as soon as it is done
/// (from the worker thread, one call at a time). Across MPI ranks, rank r takes every ranks-th
/// item and the ranks meet in rounds: each computes its next chunk on `jobs` threads (at most
/// `batch_per_rank` items, sized for about kRoundSeconds of work) and rank 0 collects the round.
/// All ranks must call this with the same `pending`.
void run_distributed(const Cluster& cluster, const std::vector<std::int64_t>& pending, int jobs, std::int64_t batch_per_rank,
                     const WorkFunction& work, const std::function<void(const std::map<std::int64_t, std::string>&)>& collect,
                     const std::function<void()>& on_item = {});

/// The number of threads for --jobs N (0 or absent: all cores).
int resolve_jobs(int requested);

}  // namespace flexloc::engine
