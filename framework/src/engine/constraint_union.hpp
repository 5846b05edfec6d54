// flexloc engine: the [[constraints]] entries of a case seen as one ConstraintSet.
#pragma once

#include "flexloc/constraints.hpp"

#include <memory>
#include <vector>

namespace flexloc::engine {

/// Several constraint sets seen as one: rows stacked in entry order, element counts concatenated,
/// aligned steps merged (sorted, duplicates removed). Every branch-aware call (values_on_branch,
/// jacobian_on_branch, describe_branches) is forwarded to each part.
class ConstraintUnion final : public ConstraintSet {
public:
    explicit ConstraintUnion(std::vector<std::shared_ptr<const ConstraintSet>> parts) : parts_(std::move(parts)) {}
    int size() const override;
    std::vector<std::string> names() const override;
    Vec values(const Vec& x) const override;
    Mat jacobian(const Vec& x) const override;
    Vec values_on_branch(const Vec& x, const Vec& branch_point) const override;
    Mat jacobian_on_branch(const Vec& x, const Vec& branch_point) const override;
    std::string describe_branches(const Vec& branch_point) const override;
    std::vector<int> element_counts(const Vec& x) const override;
    std::vector<double> aligned_steps(const Vec& x, const Vec& s, double t_max) const override;

private:
    std::vector<std::shared_ptr<const ConstraintSet>> parts_;
};

}  // namespace flexloc::engine
