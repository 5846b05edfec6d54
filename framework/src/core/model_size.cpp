#include "flexloc/model_size.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sys/resource.h>
#include <unistd.h>

namespace flexloc {

namespace {

// A cgroup memory limit in bytes (v2 memory.max, v1 memory.limit_in_bytes); 0 when none is set.
std::uint64_t cgroup_limit() {
    for (const char* path : {"/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"}) {
        std::ifstream in(path);
        std::string text;
        if (!(in >> text) || text == "max") continue;
        try {
            const unsigned long long value = std::stoull(text);
            if (value > 0 && value < (std::uint64_t{1} << 62)) return value;  // v1 writes ~2^63 for "none"
        } catch (const std::exception&) {
        }
    }
    return 0;
}

}  // namespace

std::uint64_t memory_budget_bytes() {
    const long pages = ::sysconf(_SC_PHYS_PAGES), page_size = ::sysconf(_SC_PAGE_SIZE);
    std::uint64_t budget = pages > 0 && page_size > 0 ? static_cast<std::uint64_t>(pages) * static_cast<std::uint64_t>(page_size)
                                                      : std::uint64_t{8} << 30;  // unknown: assume 8 GiB
    for (int resource : {RLIMIT_AS, RLIMIT_DATA}) {
        rlimit limit{};
        if (::getrlimit(resource, &limit) == 0 && limit.rlim_cur != RLIM_INFINITY)
            budget = std::min<std::uint64_t>(budget, limit.rlim_cur);
    }
    if (const std::uint64_t cgroup = cgroup_limit()) budget = std::min(budget, cgroup);
    return budget;
}

std::string format_bytes(double bytes) {
    static const char* const units[] = {"bytes", "kB", "MB", "GB", "TB", "PB", "EB"};
    int unit = 0;
    while (bytes >= 1000.0 && unit < 6) {
        bytes /= 1000.0;
        ++unit;
    }
    if (unit == 6 && bytes >= 1000.0) return fmt::format("{:.2g} EB", bytes);
    return fmt::format("{:.{}f} {}", bytes, unit == 0 || bytes >= 100 ? 0 : bytes >= 10 ? 1 : 2, units[unit]);
}

std::string model_size_problem(double estimated_bytes, const std::string& what) {
    const double budget = static_cast<double>(memory_budget_bytes());
    if (estimated_bytes <= budget) return {};  // a NaN or infinite estimate is refused too
    return fmt::format("the model would need about {} of memory ({}), more than the {} this process may use",
                       format_bytes(estimated_bytes), what, format_bytes(budget));
}

void require_model_fits(const ParameterSet& section, const std::string& key, double estimated_bytes,
                        const std::string& what, const std::string& fix) {
    if (std::string problem = model_size_problem(estimated_bytes, what); !problem.empty())
        throw section.error(key, problem, fix);
}

}  // namespace flexloc
