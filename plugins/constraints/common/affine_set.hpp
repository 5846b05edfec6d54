// A ConstraintSet whose constraints are affine in x once their branch is chosen: every
// constraint of Sec. 3.4 is of this kind. A derived set says which rows hold at a branch point.
#pragma once

#include "layout.hpp"

#include "flexloc/constraints.hpp"

#include <string>
#include <vector>

namespace flexloc::constraints {

/// g(x) = a'x + b. An inactive conditional row (its condition does not hold at the branch point)
/// has a = 0 and b = -inactive_value, so it is never active and never violated.
struct AffineRow {
    Vec a;
    double b = 0.0;
    std::string branch;  ///< which branch was chosen, "" for unconditional rows
};

class AffineConstraintSet : public ConstraintSet {
public:
    AffineConstraintSet(int n, std::vector<std::string> names) : n_(n), names_(std::move(names)) {}

    int size() const override { return static_cast<int>(names_.size()); }
    std::vector<std::string> names() const override { return names_; }
    Vec values(const Vec& x) const override { return evaluate(x, x, false); }
    Mat jacobian(const Vec& x) const override { return slopes(x, x, false); }
    Vec values_on_branch(const Vec& x, const Vec& branch_point) const override;
    Mat jacobian_on_branch(const Vec& x, const Vec& branch_point) const override;
    std::string describe_branches(const Vec& branch_point) const override;

protected:
    /// The rows in force at the branch point; always size() of them, in names() order. `fixed`:
    /// the branch is kept for a whole run (the *_on_branch calls of smooth optimizers), so rows
    /// that only a fixed branch can express (keeping an offset) may be switched on.
    virtual std::vector<AffineRow> rows(const Vec& branch_point, bool fixed) const = 0;
    Vec evaluate(const Vec& x, const Vec& branch_point, bool fixed) const;
    Mat slopes(const Vec& x, const Vec& branch_point, bool fixed) const;
    int n_;
    std::vector<std::string> names_;
};

}  // namespace flexloc::constraints
