#include "engine/stage_watch.hpp"

#include <fmt/format.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <map>
#include <mutex>
#include <thread>

namespace flexloc::engine {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_between(Clock::time_point a, Clock::time_point b) {
    return std::chrono::duration<double>(b - a).count();
}

struct Stage {
    std::string name;
    Clock::time_point start;
    Clock::time_point last_report;
    bool reported = false;
};

// One watcher thread for the process, started when reporting is first turned on and joined at
// exit (a static's destructor), so it never outlives what it prints to.
class Watcher {
public:
    ~Watcher() {
        {
            std::lock_guard<std::mutex> lock(mutex_);
            stopping_ = true;
        }
        wake_.notify_all();
        if (thread_.joinable()) thread_.join();
    }

    void configure(const StageReporting& reporting) {
        std::lock_guard<std::mutex> lock(mutex_);
        reporting_ = reporting;
        on_.store(reporting.out != nullptr, std::memory_order_relaxed);
        if (reporting.out && !thread_.joinable()) thread_ = std::thread([this] { watch(); });
    }

    bool on() const { return on_.load(std::memory_order_relaxed); }

    std::uint64_t begin(const std::string& name) {
        const Clock::time_point now = Clock::now();
        std::lock_guard<std::mutex> lock(mutex_);
        const std::uint64_t id = ++next_id_;
        stages_.emplace(id, Stage{name, now, now, false});
        return id;
    }

    void end(std::uint64_t id) {
        const Clock::time_point now = Clock::now();
        std::lock_guard<std::mutex> lock(mutex_);
        const auto it = stages_.find(id);
        if (it == stages_.end()) return;
        if (it->second.reported && reporting_.out)
            print(fmt::format("flexloc: {}: done after {:.1f} s\n", it->second.name, seconds_between(it->second.start, now)));
        stages_.erase(it);
    }

private:
    void print(const std::string& line) {
        std::fputs(line.c_str(), reporting_.out);
        std::fflush(reporting_.out);
    }

    void watch() {
        std::unique_lock<std::mutex> lock(mutex_);
        while (!stopping_) {
            wake_.wait_for(lock, std::chrono::milliseconds(200));
            if (stopping_ || !reporting_.out) continue;
            const Clock::time_point now = Clock::now();
            for (auto& [id, stage] : stages_) {
                const double running = seconds_between(stage.start, now);
                const bool due = stage.reported ? seconds_between(stage.last_report, now) >= reporting_.every
                                                : running >= reporting_.first_after;
                if (!due) continue;
                print(fmt::format("flexloc: {}: running for {:.0f} s\n", stage.name, running));
                stage.reported = true;
                stage.last_report = now;
            }
        }
    }

    std::mutex mutex_;
    std::condition_variable wake_;
    std::thread thread_;
    std::atomic<bool> on_{false};
    bool stopping_ = false;
    StageReporting reporting_;
    std::uint64_t next_id_ = 0;
    std::map<std::uint64_t, Stage> stages_;
};

Watcher& watcher() {
    static Watcher w;
    return w;
}

}  // namespace

void report_long_stages(const StageReporting& reporting) { watcher().configure(reporting); }

StageWatch::StageWatch(const std::string& stage) {
    if (watcher().on()) id_ = watcher().begin(stage);
}

StageWatch::~StageWatch() {
    if (id_ != 0) watcher().end(id_);
}

}  // namespace flexloc::engine
