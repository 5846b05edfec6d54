// The constraint sets of thesis Sec. 3.4 for any number of pairs on beams and plates, and user
// linear inequalities. Every row is affine in x once its branch is chosen (see AffineRow).
#pragma once

#include "affine_set.hpp"
#include "layout.hpp"

#include <memory>

namespace flexloc::constraints {

/// Def. 3.4.1 with the printed sign typo fixed: margin <= c and c + l <= L - margin for every
/// patch and direction (c the lower-left corner, l = 2a or 2b; l = 0 for point pairs).
class PatchBounds : public AffineConstraintSet {
public:
    PatchBounds(Layout layout, double margin_fraction);
protected:
    std::vector<AffineRow> rows(const Vec& branch_point, bool fixed) const override;
private:
    Layout layout_;
    double margin_fraction_;
};

/// Def. 3.4.2 (first type): a disturbance keeps l/p away from a patch's edges, per direction.
/// Two rows per (patch, disturbance, direction); branches chosen at the branch point:
///   d before the patch (d < c):      d - c + l/p <= 0                  (3.36)
///   d after the patch  (d > c + l):  c + l + l/p - d <= 0              (3.35)
///   d on the patch:                  c - d + l/p <= 0                  (3.33)
///                                    d - c - l + l/p <= 0              ((3.34) corrected: the
///                                    printed -c + d - l/p is -(3.33) and could never hold with it)
class DisturbanceClearance : public AffineConstraintSet {
public:
    DisturbanceClearance(Layout layout, double p_x, double p_y);
protected:
    std::vector<AffineRow> rows(const Vec& branch_point, bool fixed) const override;
private:
    Layout layout_;
    double p_[2];
};

/// Def. 3.4.3 (second type): two patches separated in a direction keep a gap >= l/p there, per
/// pair of patches and direction; branch = which patch comes first at the branch point:
///   i before j (c_i + l_i < c_j):  c_i + l_i + l_i/p - c_j <= 0      (3.37)/(3.39)
///   j before i:                    c_j + l_j + l_j/p - c_i <= 0      (3.38)/(3.40)
///   projections overlap:           no constraint in this direction (inactive row)
/// Two more rows per pair and direction keep the offset c_j - c_i of overlapping projections at its
/// branch-point value when the branch is fixed (smooth optimizers): a moving offset would let a
/// patch edge cut the other patch and change its element count (Figs. 3.6-3.7). With branches
/// re-chosen at every point (mfd) they are off: mfd keeps element counts in its step rule.
class PatchSpacing : public AffineConstraintSet {
public:
    PatchSpacing(Layout layout, double p_x, double p_y);
protected:
    std::vector<AffineRow> rows(const Vec& branch_point, bool fixed) const override;
private:
    Layout layout_;
    double p_[2];
};

/// Def. 3.4.4 (third type): no overlap. At least one of (3.41)-(3.44) must hold; the row is the
/// one with the smallest value at the branch point (the separation that holds best), so values(x)
/// = min_k g_k^o(x), <= 0 exactly when the patches are apart by >= l/n in some direction. One row
/// per pair of patches. (The thesis imposes it only once both projections overlap; taking it
/// always is equivalent for feasibility up to the gap l/n.)
class PatchOverlap : public AffineConstraintSet {
public:
    PatchOverlap(Layout layout, double n_x, double n_y);
protected:
    std::vector<AffineRow> rows(const Vec& branch_point, bool fixed) const override;
private:
    Layout layout_;
    double n_[2];
};

/// User inequalities A x <= b (A m x n, row-major in the config).
class LinearInequalities : public AffineConstraintSet {
public:
    LinearInequalities(Mat A, Vec b, std::vector<std::string> names);
protected:
    std::vector<AffineRow> rows(const Vec& branch_point, bool fixed) const override;
private:
    Mat A_;
    Vec b_;
};

/// Adds element counts to a layout-based set.
template <class Base>
class WithElementCounts : public Base {
public:
    template <class... Args>
    explicit WithElementCounts(const Layout& layout, Args&&... args)
        : Base(layout, std::forward<Args>(args)...), counted_(layout) {}
    std::vector<int> element_counts(const Vec& x) const override {
        return flexloc::constraints::element_counts(counted_, x);
    }
    std::vector<double> aligned_steps(const Vec& x, const Vec& s, double t_max) const override {
        return flexloc::constraints::aligned_steps(counted_, x, s, t_max);
    }
private:
    Layout counted_;
};

}  // namespace flexloc::constraints
