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
    // --- conditional constraints (Defs. 3.4.2-3.4.4) -------------------------------------------
    // They switch with the patches' relative order. values(x)/jacobian(x) choose the branches at x
    // itself (the thesis' rule: mfd re-evaluates them every iteration; feasibility checks use it).
    // The *_on_branch forms choose them at `branch_point` instead, so a smooth optimizer passing its
    // start point sees one smooth (here: affine) function per constraint. Sets without branches
    // need not override these.
    virtual Vec values_on_branch(const Vec& x, const Vec& branch_point) const {
        (void)branch_point;
        return values(x);
    }
    virtual Mat jacobian_on_branch(const Vec& x, const Vec& branch_point) const {
        (void)branch_point;
        return jacobian(x);
    }
    /// Which branch each conditional constraint takes at `branch_point`, one line each ("" if none).
    virtual std::string describe_branches(const Vec& branch_point) const {
        (void)branch_point;
        return {};
    }
    /// Finite-element counts of the PZT patches at x, per patch and direction (Sec. 3.5 step 6:
    /// they must not change during an optimization). Empty when the set does not track them.
    virtual std::vector<int> element_counts(const Vec& x) const {
        (void)x;
        return {};
    }

    /// Step sizes t in (0, t_max) at which x + t s puts a foreign mesh line exactly on a node of a
    /// patch (Figs. 3.6-3.7: the t0, t1, t2 that give back a patch its element count), ascending.
    virtual std::vector<double> aligned_steps(const Vec& x, const Vec& s, double t_max) const {
        (void)x;
        (void)s;
        (void)t_max;
        return {};
    }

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
