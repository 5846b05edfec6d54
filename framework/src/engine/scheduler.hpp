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

/// Runs `work` for every index on `jobs` threads (dynamic scheduling: the next free thread takes
/// the next index). `on_item` (may be empty) is called after each item, from the worker thread.
/// An exception from `work` stops the run and is rethrown here.
std::map<std::int64_t, std::string> run_threads(const std::vector<std::int64_t>& indices, int jobs, const WorkFunction& work,
                                                const std::function<void()>& on_item = {});

/// Splits `pending` into batches of `batch_per_rank * ranks` items; rank r takes every
/// ranks-th item of a batch, computes it on `jobs` threads, and rank 0 receives the batch's
/// results through `collect` (called on rank 0 only, once per batch, in batch order), so it can
/// journal them before the next batch starts. All ranks must call this with the same `pending`.
void run_distributed(const Cluster& cluster, const std::vector<std::int64_t>& pending, int jobs, std::int64_t batch_per_rank,
                     const WorkFunction& work, const std::function<void(const std::map<std::int64_t, std::string>&)>& collect,
                     const std::function<void()>& on_item = {});

/// The number of threads for --jobs N (0 or absent: all cores).
int resolve_jobs(int requested);

}  // namespace flexloc::engine
