#include "engine/scheduler.hpp"

#include "flexloc/errors.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <exception>
#include <mutex>
#include <thread>

namespace flexloc::engine {

int resolve_jobs(int requested) {
    if (requested > 0) return requested;
    const unsigned cores = std::thread::hardware_concurrency();
    return cores > 0 ? static_cast<int>(cores) : 1;
}

std::map<std::int64_t, std::string> run_threads(const std::vector<std::int64_t>& indices, int jobs, const WorkFunction& work,
                                                const std::function<void()>& on_item, const ResultFunction& on_result) {
    std::map<std::int64_t, std::string> results;
    std::mutex results_mutex;
    std::atomic<size_t> next{0};
    std::atomic<bool> failed{false};
    std::exception_ptr failure;
    auto worker = [&](int id) {
        while (!failed) {
            const size_t k = next++;
            if (k >= indices.size()) return;
            try {
                std::string line = work(id, indices[k]);
                {
                    std::lock_guard lock(results_mutex);
                    if (on_result) on_result(indices[k], line);
                    results.emplace(indices[k], std::move(line));
                }
                if (on_item) on_item();
            } catch (...) {
                std::lock_guard lock(results_mutex);
                if (!failure) failure = std::current_exception();
                failed = true;
            }
        }
    };
    const int threads = std::max(1, std::min<int>(jobs, static_cast<int>(indices.size())));
    if (threads == 1) {
        worker(0);  // no thread for the serial case: same code path, easier to debug
    } else {
        std::vector<std::thread> pool;
        for (int t = 0; t < threads; ++t) pool.emplace_back(worker, t);
        for (std::thread& t : pool) t.join();
    }
    if (failure) std::rethrow_exception(failure);
    return results;
}

namespace {

// Results as "index<TAB>line\n" records: lines never hold a newline, so this splits unambiguously.
std::string encode(const std::map<std::int64_t, std::string>& results) {
    std::string text;
    for (const auto& [index, line] : results) {
        if (line.find('\n') != std::string::npos) throw Error("internal: a work result holds a newline");
        text += fmt::format("{}\t{}\n", index, line);
    }
    return text;
}

std::map<std::int64_t, std::string> decode(const std::string& text) {
    std::map<std::int64_t, std::string> results;
    size_t pos = 0;
    while (pos < text.size()) {
        const size_t tab = text.find('\t', pos), end = text.find('\n', pos);
        results.emplace(std::stoll(text.substr(pos, tab - pos)), text.substr(tab + 1, end - tab - 1));
        pos = end + 1;
    }
    return results;
}

}  // namespace

void run_distributed(const Cluster& cluster, const std::vector<std::int64_t>& pending, int jobs, std::int64_t batch_per_rank,
                     const WorkFunction& work, const std::function<void(const std::map<std::int64_t, std::string>&)>& collect,
                     const std::function<void()>& on_item) {
    if (!cluster.distributed()) {
        // One process: every result is collected as soon as it is finished (the sweep journals it
        // then), while the threads keep taking the next items.
        run_threads(pending, jobs, work, on_item,
                    [&](std::int64_t index, const std::string& line) { collect({{index, line}}); });
        return;
    }
    const std::int64_t ranks = cluster.size();
    const std::int64_t total = static_cast<std::int64_t>(pending.size());
    std::vector<std::int64_t> mine;  // every ranks-th item, from this rank's position
    for (std::int64_t k = cluster.rank(); k < total; k += ranks) mine.push_back(pending[static_cast<size_t>(k)]);
    const std::int64_t most = std::max<std::int64_t>(1, batch_per_rank);
    std::int64_t chunk = std::min<std::int64_t>(most, std::max(1, jobs));
    size_t cursor = 0;
    // Rounds until every rank is done: each rank computes its next chunk, rank 0 collects what all
    // ranks finished. A rank that is done still takes part in the gathers (with no results).
    while (!cluster.all_ok(cursor >= mine.size())) {
        const size_t end = std::min(mine.size(), cursor + static_cast<size_t>(chunk));
        const std::vector<std::int64_t> slice(mine.begin() + static_cast<std::ptrdiff_t>(cursor),
                                              mine.begin() + static_cast<std::ptrdiff_t>(end));
        cursor = end;
        const auto start = std::chrono::steady_clock::now();
        std::string error;
        std::map<std::int64_t, std::string> results;
        try {
            results = run_threads(slice, jobs, work, on_item);
        } catch (const std::exception& e) {
            error = e.what();
        }
        // Every rank learns whether the round failed anywhere, so none waits in a gather forever.
        if (!cluster.all_ok(error.empty())) {
            if (!error.empty()) throw Error(error);
            throw Error(fmt::format("another MPI rank failed (see its message); stopping rank {}", cluster.rank()));
        }
        const std::string all = cluster.gather_text(encode(results));
        if (cluster.root()) collect(decode(all));
        // Size the next chunk for about kRoundSeconds of work at this round's pace, so an
        // interruption loses little whatever an item costs.
        if (!slice.empty()) {
            const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
            const double per_item = seconds / static_cast<double>(slice.size());
            const double wanted = per_item > 0.0 ? kRoundSeconds / per_item : static_cast<double>(most);
            chunk = std::clamp<std::int64_t>(static_cast<std::int64_t>(std::min(wanted, static_cast<double>(most))), 1, most);
        }
    }
}

}  // namespace flexloc::engine
