#include "engine/constraint_union.hpp"

#include <algorithm>

namespace flexloc::engine {

int ConstraintUnion::size() const {
    int m = 0;
    for (const auto& p : parts_) m += p->size();
    return m;
}

std::vector<std::string> ConstraintUnion::names() const {
    std::vector<std::string> out;
    for (const auto& p : parts_)
        for (auto& name : p->names()) out.push_back(std::move(name));
    return out;
}

namespace {
template <class F>
Vec stack_values(const std::vector<std::shared_ptr<const ConstraintSet>>& parts, int m, F&& part_values) {
    Vec out(m);
    int row = 0;
    for (const auto& p : parts) {
        const Vec v = part_values(*p);
        out.segment(row, v.size()) = v;
        row += static_cast<int>(v.size());
    }
    return out;
}
template <class F>
Mat stack_rows(const std::vector<std::shared_ptr<const ConstraintSet>>& parts, int m, int n, F&& part_rows) {
    Mat out(m, n);
    int row = 0;
    for (const auto& p : parts) {
        const Mat r = part_rows(*p);
        out.middleRows(row, r.rows()) = r;
        row += static_cast<int>(r.rows());
    }
    return out;
}
}  // namespace

Vec ConstraintUnion::values(const Vec& x) const {
    return stack_values(parts_, size(), [&](const ConstraintSet& p) { return p.values(x); });
}
Mat ConstraintUnion::jacobian(const Vec& x) const {
    return stack_rows(parts_, size(), static_cast<int>(x.size()), [&](const ConstraintSet& p) { return p.jacobian(x); });
}
Vec ConstraintUnion::values_on_branch(const Vec& x, const Vec& bp) const {
    return stack_values(parts_, size(), [&](const ConstraintSet& p) { return p.values_on_branch(x, bp); });
}
Mat ConstraintUnion::jacobian_on_branch(const Vec& x, const Vec& bp) const {
    return stack_rows(parts_, size(), static_cast<int>(x.size()),
                      [&](const ConstraintSet& p) { return p.jacobian_on_branch(x, bp); });
}
std::string ConstraintUnion::describe_branches(const Vec& bp) const {
    std::string out;
    for (const auto& p : parts_) {
        const std::string d = p->describe_branches(bp);
        if (!d.empty()) out += (out.empty() ? "" : "\n") + d;
    }
    return out;
}
std::vector<int> ConstraintUnion::element_counts(const Vec& x) const {
    std::vector<int> out;
    for (const auto& p : parts_)
        for (int c : p->element_counts(x)) out.push_back(c);
    return out;
}
std::vector<double> ConstraintUnion::aligned_steps(const Vec& x, const Vec& s, double t_max) const {
    std::vector<double> out;
    for (const auto& p : parts_)
        for (double t : p->aligned_steps(x, s, t_max)) out.push_back(t);
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
    return out;
}

}  // namespace flexloc::engine
