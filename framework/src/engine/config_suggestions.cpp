// "Did you mean": the edit distance and closest match behind the suggestions of config errors.
#include "flexloc/engine/config.hpp"

#include <algorithm>
#include <cctype>

namespace flexloc::engine {

int edit_distance(const std::string& a_in, const std::string& b_in) {
    auto lower = [](std::string s) {
        for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
        return s;
    };
    const std::string a = lower(a_in), b = lower(b_in);
    const std::size_t n = a.size(), m = b.size();
    // Optimal string alignment: Levenshtein plus adjacent transpositions ("alhpa" -> "alpha" is 1).
    std::vector<std::vector<int>> d(n + 1, std::vector<int>(m + 1, 0));
    for (std::size_t i = 0; i <= n; ++i) d[i][0] = static_cast<int>(i);
    for (std::size_t j = 0; j <= m; ++j) d[0][j] = static_cast<int>(j);
    for (std::size_t i = 1; i <= n; ++i) {
        for (std::size_t j = 1; j <= m; ++j) {
            const int cost = a[i - 1] == b[j - 1] ? 0 : 1;
            d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + cost});
            if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1])
                d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
        }
    }
    return d[n][m];
}

std::string closest_match(const std::string& word, const std::vector<std::string>& candidates) {
    // Short words tolerate fewer edits, otherwise every two-letter key "resembles" every other.
    const int allowed = word.size() <= 3 ? 1 : word.size() <= 6 ? 2 : 3;
    std::string best;
    int best_distance = allowed + 1;
    for (const auto& candidate : candidates) {
        const int distance = edit_distance(word, candidate);
        if (distance < best_distance && distance < static_cast<int>(std::max(word.size(), candidate.size()))) {
            best = candidate;
            best_distance = distance;
        }
    }
    return best;
}

}  // namespace flexloc::engine
