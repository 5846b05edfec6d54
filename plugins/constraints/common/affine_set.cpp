#include "affine_set.hpp"

#include "flexloc/errors.hpp"

#include <fmt/format.h>

namespace flexloc::constraints {

namespace {
void check_size(const Vec& x, int n, const char* what) {
    if (x.size() != n) throw Error(fmt::format("constraints: {} has {} entries, expected {}", what, x.size(), n));
}
}  // namespace

Vec AffineConstraintSet::values_on_branch(const Vec& x, const Vec& branch_point) const {
    return evaluate(x, branch_point, true);
}

Mat AffineConstraintSet::jacobian_on_branch(const Vec& x, const Vec& branch_point) const {
    return slopes(x, branch_point, true);
}

Vec AffineConstraintSet::evaluate(const Vec& x, const Vec& branch_point, bool fixed) const {
    check_size(x, n_, "x");
    check_size(branch_point, n_, "branch point");
    const auto r = rows(branch_point, fixed);
    Vec g(size());
    for (int j = 0; j < size(); ++j) g[j] = r[j].a.dot(x) + r[j].b;
    return g;
}

Mat AffineConstraintSet::slopes(const Vec& x, const Vec& branch_point, bool fixed) const {
    check_size(x, n_, "x");
    check_size(branch_point, n_, "branch point");
    const auto r = rows(branch_point, fixed);
    Mat jac(size(), n_);
    for (int j = 0; j < size(); ++j) jac.row(j) = r[j].a.transpose();
    return jac;
}

std::string AffineConstraintSet::describe_branches(const Vec& branch_point) const {
    const auto r = rows(branch_point, true);
    std::string out;
    for (int j = 0; j < size(); ++j)
        if (!r[j].branch.empty()) out += fmt::format("{}{}: {}", out.empty() ? "" : "\n", names_[j], r[j].branch);
    return out;
}

}  // namespace flexloc::constraints
