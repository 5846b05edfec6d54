#include "engine/progress.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <unistd.h>

namespace flexloc::engine {

Progress::Progress(std::string label, std::int64_t total, std::FILE* out, bool enabled)
    : label_(std::move(label)), total_(std::max<std::int64_t>(total, 1)), out_(out), enabled_(enabled),
      terminal_(enabled && ::isatty(::fileno(out))), start_(std::chrono::steady_clock::now()), last_draw_(start_) {}

std::string Progress::format_duration(double seconds) {
    if (!(seconds >= 0) || seconds > 1e7) return "--";
    const long s = static_cast<long>(seconds + 0.5);
    if (s >= 3600) return fmt::format("{}h{:02}m", s / 3600, (s % 3600) / 60);
    if (s >= 60) return fmt::format("{}m{:02}s", s / 60, s % 60);
    return fmt::format("{}s", s);
}

void Progress::update(std::int64_t done) {
    if (!enabled_) return;
    std::lock_guard lock(mutex_);
    done_ = done;
    const auto now = std::chrono::steady_clock::now();
    const double since_draw = std::chrono::duration<double>(now - last_draw_).count();
    const int decile = static_cast<int>(10 * done_ / total_);
    // A terminal redraws at most 10 times a second; a log gets a line per 10 % or per 10 s.
    if (terminal_ ? since_draw >= 0.1 : (decile > last_decile_ || since_draw >= 10.0)) {
        last_decile_ = decile;
        last_draw_ = now;
        draw(false);
    }
}

void Progress::finish() {
    if (!enabled_) return;
    std::lock_guard lock(mutex_);
    draw(true);
}

void Progress::draw(bool final_line) {
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    const std::int64_t fresh = done_ - already_;
    const double rate = elapsed > 0 ? static_cast<double>(fresh) / elapsed : 0.0;
    const double eta = rate > 0 ? static_cast<double>(total_ - done_) / rate : -1.0;
    const double fraction = static_cast<double>(done_) / static_cast<double>(total_);
    if (terminal_) {
        constexpr int width = 30;
        const int filled = static_cast<int>(fraction * width);
        std::string bar(static_cast<size_t>(filled), '#');
        bar.resize(width, '.');
        fmt::print(out_, "\r{} [{}] {}/{} {:5.1f}% {:.0f}/s {} {}\x1b[K", label_, bar, done_, total_, 100 * fraction, rate,
                   final_line ? "in" : "ETA", format_duration(final_line ? elapsed : eta));
        if (final_line) fmt::print(out_, "\n");
    } else if (final_line) {
        fmt::print(out_, "{}: {}/{} done in {} ({:.1f} per second)\n", label_, done_, total_, format_duration(elapsed), rate);
    } else {
        fmt::print(out_, "{}: {}/{} ({:.0f}%), {:.1f} per second, ETA {}\n", label_, done_, total_, 100 * fraction, rate,
                   format_duration(eta));
    }
    std::fflush(out_);
}

}  // namespace flexloc::engine
