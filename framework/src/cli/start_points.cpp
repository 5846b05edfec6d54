#include "cli/start_points.hpp"

#include "flexloc/errors.hpp"

#include <fmt/format.h>

#include <random>

namespace flexloc::cli {

Vec start_point(const engine::Case& c, const Vec& first, unsigned seed, int k) {
    if (k == 1) return first;
    std::mt19937_64 rng(static_cast<std::uint64_t>(seed) * 1000003ull + static_cast<std::uint64_t>(k));
    Vec x(first.size());
    for (int i = 0; i < x.size(); ++i) {
        const double u = static_cast<double>(rng() >> 11) * 0x1.0p-53;
        x[i] = c.bounds.lower[i] + u * (c.bounds.upper[i] - c.bounds.lower[i]);
    }
    return x;
}

std::vector<Vec> choose_starts(const engine::Case& c, const Vec& first, unsigned seed, int count, int search) {
    std::vector<Vec> starts;
    if (search <= 0) {
        for (int k = 1; k <= count; ++k) starts.push_back(start_point(c, first, seed, k));
        return starts;
    }
    for (int k = 1; k <= search + 1 && static_cast<int>(starts.size()) < count; ++k) {
        Vec x = start_point(c, first, seed, k);
        if (engine::max_violation(c, x) <= 0.0) starts.push_back(std::move(x));
    }
    if (static_cast<int>(starts.size()) < count)
        throw Error(fmt::format("--start-search {}: {} of the config's start point and {} random points inside the "
                                "bounds (seed {}) satisfy every constraint, {} needed (fix: raise N, try another "
                                "--seed, or check that the constraints leave room for the pairs)",
                                search, starts.size(), search, seed, count));
    return starts;
}

}  // namespace flexloc::cli
