// flexloc SDK: constraints g(x) <= 0 on the design vector (Sec. 3.4).
#pragma once

#include "flexloc/types.hpp"

#include <string>
#include <vector>

namespace flexloc {

class ConstraintSet {
public:
    virtual ~ConstraintSet() = default;
    virtual int size() const = 0;
    /// One name per constraint, e.g. "pair1.x >= 0.05" or "no overlap(patch1, patch2)".
    virtual std::vector<std::string> names() const = 0;
    /// g(x); feasible when every entry is <= 0.
    virtual Vec values(const Vec& x) const = 0;
    /// dg/dx, size() x n.
    virtual Mat jacobian(const Vec& x) const = 0;
    /// Indices j with g_j(x) > -eps (the active set of Sec. 3.5 step 4).
    std::vector<int> active(const Vec& x, double eps) const {
        const Vec g = values(x);
        std::vector<int> out;
        for (int j = 0; j < g.size(); ++j)
            if (g[j] > -eps) out.push_back(j);
        return out;
    }
};

}  // namespace flexloc
