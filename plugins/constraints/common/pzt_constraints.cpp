#include "pzt_constraints.hpp"

#include "flexloc/errors.hpp"

#include <fmt/format.h>

#include <algorithm>

namespace flexloc::constraints {

namespace {

// Row of a constraint that is off at the branch point: never active, never violated. Its value
// -scale (the structure length) keeps it far from any active-set threshold.
AffineRow inactive(int n, double scale, std::string why) {
    AffineRow r;
    r.a = Vec::Zero(n);
    r.b = -scale;
    r.branch = std::move(why);
    return r;
}

// g = sum coef_k * corner_k + constant, written on the design variables (corner = x - offset).
struct RowBuilder {
    const Layout& layout;
    AffineRow row;
    RowBuilder(const Layout& l, double constant) : layout(l) {
        row.a = Vec::Zero(l.n);
        row.b = constant;
    }
    RowBuilder& corner(int p, int dir, double coef) {
        const Patch& patch = layout.patches[p];
        row.a[patch.variable[dir]] += coef;
        row.b -= coef * patch.offset[dir];
        return *this;
    }
    AffineRow done(std::string branch = {}) {
        row.branch = std::move(branch);
        return row;
    }
};

std::vector<std::string> bound_names(const Layout& l) {
    std::vector<std::string> names;
    for (const Patch& p : l.patches)
        for (int d = 0; d < l.dims; ++d) {
            names.push_back(fmt::format("{}.{} >= margin (3.25)", p.label, Layout::axis(d)));
            names.push_back(fmt::format("{}.{} + size <= {} - margin (3.26)", p.label, Layout::axis(d),
                                        d == 0 ? "Lx" : "Ly"));
        }
    return names;
}

std::vector<std::string> clearance_names(const Layout& l) {
    std::vector<std::string> names;
    for (const Patch& p : l.patches)
        for (const Point& q : l.disturbances)
            for (int d = 0; d < l.dims; ++d)
                for (int k = 1; k <= 2; ++k)
                    names.push_back(fmt::format("clearance({}, {}, {}) #{}", p.label, q.label, Layout::axis(d), k));
    return names;
}

std::vector<std::string> spacing_names(const Layout& l) {
    std::vector<std::string> names;
    for (std::size_t i = 0; i < l.patches.size(); ++i)
        for (std::size_t j = i + 1; j < l.patches.size(); ++j)
            for (int d = 0; d < l.dims; ++d) {
                names.push_back(fmt::format("spacing({}, {}, {})", l.patches[i].label, l.patches[j].label,
                                            Layout::axis(d)));
                for (const char* sign : {"+", "-"})
                    names.push_back(fmt::format("offset kept({}, {}, {}) {}", l.patches[i].label, l.patches[j].label,
                                                Layout::axis(d), sign));
            }
    return names;
}

std::vector<std::string> overlap_names(const Layout& l) {
    std::vector<std::string> names;
    for (std::size_t i = 0; i < l.patches.size(); ++i)
        for (std::size_t j = i + 1; j < l.patches.size(); ++j)
            names.push_back(fmt::format("no overlap({}, {})", l.patches[i].label, l.patches[j].label));
    return names;
}

void require_positive(const Layout& l, const char* who) {
    for (const Patch& p : l.patches)
        for (int d = 0; d < l.dims; ++d)
            if (!(p.size[d] > 0)) throw Error(fmt::format("{}: patch '{}' needs a positive size", who, p.label));
}

}  // namespace

// ---------------------------------------------------------------------------------------------
PatchBounds::PatchBounds(Layout layout, double margin_fraction)
    : AffineConstraintSet(layout.n, bound_names(layout)), layout_(std::move(layout)), margin_fraction_(margin_fraction) {}

std::vector<AffineRow> PatchBounds::rows(const Vec&, bool) const {
    std::vector<AffineRow> out;
    for (int p = 0; p < static_cast<int>(layout_.patches.size()); ++p)
        for (int d = 0; d < layout_.dims; ++d) {
            const double margin = margin_fraction_ * layout_.length[d];
            const double l = layout_.patches[p].size[d];
            out.push_back(RowBuilder(layout_, margin).corner(p, d, -1.0).done());                            // -c + eps
            out.push_back(RowBuilder(layout_, l - layout_.length[d] + margin).corner(p, d, 1.0).done());  // c + l - (L - eps)
        }
    return out;
}

// ---------------------------------------------------------------------------------------------
DisturbanceClearance::DisturbanceClearance(Layout layout, double p_x, double p_y)
    : AffineConstraintSet(layout.n, clearance_names(layout)), layout_(std::move(layout)), p_{p_x, p_y} {
    require_positive(layout_, "disturbance_clearance");
}

std::vector<AffineRow> DisturbanceClearance::rows(const Vec& bp, bool) const {
    std::vector<AffineRow> out;
    for (int p = 0; p < static_cast<int>(layout_.patches.size()); ++p)
        for (const Point& q : layout_.disturbances)
            for (int d = 0; d < layout_.dims; ++d) {
                const double c = layout_.corner(bp, p, d);
                const double dd = q.position[d];
                const double l = layout_.patches[p].size[d];
                const double h = l / p_[d];
                const double L = layout_.length[d];
                if (dd < c) {
                    out.push_back(RowBuilder(layout_, dd + h).corner(p, d, -1.0).done(
                        fmt::format("{} before the patch: d - c + l/p <= 0 (3.36)", q.label)));
                    out.push_back(inactive(layout_.n, L, "unused in this branch"));
                } else if (dd > c + l) {
                    out.push_back(RowBuilder(layout_, l + h - dd).corner(p, d, 1.0).done(
                        fmt::format("{} after the patch: c + l + l/p - d <= 0 (3.35)", q.label)));
                    out.push_back(inactive(layout_.n, L, "unused in this branch"));
                } else {
                    out.push_back(RowBuilder(layout_, h - dd).corner(p, d, 1.0).done(
                        fmt::format("{} on the patch: c - d + l/p <= 0 (3.33)", q.label)));
                    out.push_back(RowBuilder(layout_, dd - l + h).corner(p, d, -1.0).done(
                        fmt::format("{} on the patch: d - c - l + l/p <= 0 ((3.34) corrected)", q.label)));
                }
            }
    return out;
}

// ---------------------------------------------------------------------------------------------
PatchSpacing::PatchSpacing(Layout layout, double p_x, double p_y)
    : AffineConstraintSet(layout.n, spacing_names(layout)), layout_(std::move(layout)), p_{p_x, p_y} {
    require_positive(layout_, "patch_spacing");
}

std::vector<AffineRow> PatchSpacing::rows(const Vec& bp, bool fixed) const {
    std::vector<AffineRow> out;
    const int m = static_cast<int>(layout_.patches.size());
    for (int i = 0; i < m; ++i)
        for (int j = i + 1; j < m; ++j)
            for (int d = 0; d < layout_.dims; ++d) {
                const double ci = layout_.corner(bp, i, d), cj = layout_.corner(bp, j, d);
                const double li = layout_.patches[i].size[d], lj = layout_.patches[j].size[d];
                const auto& a = layout_.patches[i].label;
                const auto& b = layout_.patches[j].label;
                if (ci + li < cj) {
                    out.push_back(RowBuilder(layout_, li + li / p_[d]).corner(i, d, 1.0).corner(j, d, -1.0).done(
                        fmt::format("{} before {} in {}: c_i + l + l/p - c_j <= 0 (3.37)", a, b, Layout::axis(d))));
                } else if (cj + lj < ci) {
                    out.push_back(RowBuilder(layout_, lj + lj / p_[d]).corner(j, d, 1.0).corner(i, d, -1.0).done(
                        fmt::format("{} before {} in {}: c_j + l + l/p - c_i <= 0 (3.38)", b, a, Layout::axis(d))));
                } else {
                    out.push_back(inactive(layout_.n, layout_.length[d],
                                           fmt::format("projections overlap in {}: off", Layout::axis(d))));
                }
                const bool overlapping = !(ci + li < cj) && !(cj + lj < ci);
                if (fixed && overlapping) {
                    // +-(c_j - c_i - offset0) <= 0: the offset of the start is kept.
                    const double offset0 = cj - ci;
                    out.push_back(RowBuilder(layout_, -offset0).corner(j, d, 1.0).corner(i, d, -1.0).done(
                        fmt::format("offset c_j - c_i = {:.6g} kept in {} (element counts)", offset0, Layout::axis(d))));
                    out.push_back(RowBuilder(layout_, offset0).corner(i, d, 1.0).corner(j, d, -1.0).done(
                        fmt::format("offset c_j - c_i = {:.6g} kept in {} (element counts)", offset0, Layout::axis(d))));
                } else {
                    out.push_back(inactive(layout_.n, layout_.length[d], ""));
                    out.push_back(inactive(layout_.n, layout_.length[d], ""));
                }
            }
    return out;
}

// ---------------------------------------------------------------------------------------------
PatchOverlap::PatchOverlap(Layout layout, double n_x, double n_y)
    : AffineConstraintSet(layout.n, overlap_names(layout)), layout_(std::move(layout)), n_{n_x, n_y} {
    require_positive(layout_, "patch_overlap");
}

std::vector<AffineRow> PatchOverlap::rows(const Vec& bp, bool) const {
    std::vector<AffineRow> out;
    const int m = static_cast<int>(layout_.patches.size());
    for (int i = 0; i < m; ++i)
        for (int j = i + 1; j < m; ++j) {
            // The candidates (3.41)-(3.44): j right of i, i right of j, j above i, i above j.
            std::vector<AffineRow> candidates;
            for (int d = 0; d < layout_.dims; ++d) {
                const double li = layout_.patches[i].size[d], lj = layout_.patches[j].size[d];
                const char* ax = Layout::axis(d);
                candidates.push_back(RowBuilder(layout_, li + li / n_[d]).corner(i, d, 1.0).corner(j, d, -1.0).done(
                    fmt::format("separated in {} ({} first): c_i + l + l/n - c_j <= 0 ({})", ax,
                                layout_.patches[i].label, d == 0 ? "3.41" : "3.43")));
                candidates.push_back(RowBuilder(layout_, lj + lj / n_[d]).corner(j, d, 1.0).corner(i, d, -1.0).done(
                    fmt::format("separated in {} ({} first): c_j + l + l/n - c_i <= 0 ({})", ax,
                                layout_.patches[j].label, d == 0 ? "3.42" : "3.44")));
            }
            std::size_t best = 0;
            for (std::size_t k = 1; k < candidates.size(); ++k)
                if (candidates[k].a.dot(bp) + candidates[k].b < candidates[best].a.dot(bp) + candidates[best].b)
                    best = k;
            out.push_back(candidates[best]);
        }
    return out;
}

// ---------------------------------------------------------------------------------------------
LinearInequalities::LinearInequalities(Mat A, Vec b, std::vector<std::string> names)
    : AffineConstraintSet(static_cast<int>(A.cols()), std::move(names)), A_(std::move(A)), b_(std::move(b)) {}

std::vector<AffineRow> LinearInequalities::rows(const Vec&, bool) const {
    std::vector<AffineRow> out;
    for (int r = 0; r < A_.rows(); ++r) {
        AffineRow row;
        row.a = A_.row(r).transpose();
        row.b = -b_[r];
        out.push_back(row);
    }
    return out;
}

}  // namespace flexloc::constraints
