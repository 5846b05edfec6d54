// Small analytic Problems for the optimizer plugins' tests (header only, not part of any plugin).
#pragma once

#include "flexloc/constraints.hpp"
#include "flexloc/errors.hpp"
#include "flexloc/optimizer.hpp"

#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <vector>

namespace flexloc::testing {

/// Constraints g(x) <= 0 given by lambdas (value and gradient of each).
class LambdaConstraints : public ConstraintSet {
public:
    struct Entry {
        std::string name;
        std::function<double(const Vec&)> value;
        std::function<Vec(const Vec&)> gradient;
    };
    explicit LambdaConstraints(std::vector<Entry> entries) : entries_(std::move(entries)) {}
    int size() const override { return static_cast<int>(entries_.size()); }
    std::vector<std::string> names() const override {
        std::vector<std::string> out;
        for (const auto& e : entries_) out.push_back(e.name);
        return out;
    }
    Vec values(const Vec& x) const override {
        Vec g(size());
        for (int j = 0; j < size(); ++j) g[j] = entries_[j].value(x);
        return g;
    }
    Mat jacobian(const Vec& x) const override {
        Mat jac(size(), x.size());
        for (int j = 0; j < size(); ++j) jac.row(j) = entries_[j].gradient(x).transpose();
        return jac;
    }

private:
    std::vector<Entry> entries_;
};

/// A Problem from lambdas; counts evaluations and keeps every reported record.
class AnalyticProblem : public Problem {
public:
    std::function<double(const Vec&)> f;
    std::function<Vec(const Vec&)> grad;
    Bounds box;
    std::unique_ptr<ConstraintSet> extra;
    std::vector<IterationRecord> reported;
    int n = 0;

    AnalyticProblem(int dim, std::function<double(const Vec&)> f_, std::function<Vec(const Vec&)> g_)
        : f(std::move(f_)), grad(std::move(g_)), n(dim) {
        box.lower = Vec::Constant(n, -std::numeric_limits<double>::infinity());
        box.upper = Vec::Constant(n, std::numeric_limits<double>::infinity());
    }

    int dimension() const override { return n; }
    Bounds bounds() const override { return box; }
    std::vector<std::string> variable_names() const override {
        std::vector<std::string> out;
        // Appending (not "x" + to_string) avoids GCC 12's false -Wrestrict in basic_string::replace.
        for (int i = 0; i < n; ++i) out.push_back(std::string("x").append(std::to_string(i + 1)));
        return out;
    }
    ObjectiveValue evaluate(const Vec& x, bool gradient) override {
        ++f_count;
        ObjectiveValue v;
        v.J = f(x);  // may throw NumericalError
        if (gradient) {
            ++g_count;
            v.gradient = grad(x);
        }
        return v;
    }
    const ConstraintSet* constraints() const override { return extra.get(); }
    void report(const IterationRecord& record) override { reported.push_back(record); }
    int f_evals() const override { return f_count; }
    int g_evals() const override { return g_count; }

    int f_count = 0, g_count = 0;
};

inline double rosenbrock(const Vec& x) {
    return 100.0 * std::pow(x[1] - x[0] * x[0], 2) + std::pow(1.0 - x[0], 2);
}
inline Vec rosenbrock_gradient(const Vec& x) {
    Vec g(2);
    g[0] = -400.0 * x[0] * (x[1] - x[0] * x[0]) - 2.0 * (1.0 - x[0]);
    g[1] = 200.0 * (x[1] - x[0] * x[0]);
    return g;
}

/// HS71: min x1 x4 (x1 + x2 + x3) + x3, s.t. x1 x2 x3 x4 >= 25, sum x_i^2 = 40, 1 <= x_i <= 5.
/// Optimum f* = 17.0140173, x* = (1, 4.7429994, 3.8211503, 1.3794082). The multipliers at x*
/// (0.552 for the product, 0.161 for sum x^2 <= 40, 1.088 for x1 >= 1; checked by hand from the
/// KKT equations) are all >= 0, so "sum x^2 <= 40" alone has the same optimum ("HS71-type", what
/// a feasible-directions method can handle); `equality` adds "sum x^2 >= 40" for the true HS71.
inline std::unique_ptr<AnalyticProblem> make_hs71(bool equality = false) {
    auto p = std::make_unique<AnalyticProblem>(
        4, [](const Vec& x) { return x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2]; },
        [](const Vec& x) {
            Vec g(4);
            g << x[3] * (2 * x[0] + x[1] + x[2]), x[0] * x[3], x[0] * x[3] + 1.0, x[0] * (x[0] + x[1] + x[2]);
            return g;
        });
    p->box.lower = Vec::Constant(4, 1.0);
    p->box.upper = Vec::Constant(4, 5.0);
    std::vector<LambdaConstraints::Entry> c;
    c.push_back({"x1 x2 x3 x4 >= 25", [](const Vec& x) { return 25.0 - x.prod(); },
                 [](const Vec& x) {
                     Vec g(4);
                     g << -x[1] * x[2] * x[3], -x[0] * x[2] * x[3], -x[0] * x[1] * x[3], -x[0] * x[1] * x[2];
                     return g;
                 }});
    c.push_back({"sum x^2 <= 40", [](const Vec& x) { return x.squaredNorm() - 40.0; },
                 [](const Vec& x) { return Vec(2.0 * x); }});
    if (equality)
        c.push_back({"sum x^2 >= 40", [](const Vec& x) { return 40.0 - x.squaredNorm(); },
                     [](const Vec& x) { return Vec(-2.0 * x); }});
    p->extra = std::make_unique<LambdaConstraints>(std::move(c));
    return p;
}
inline constexpr double hs71_f_opt = 17.0140173;
inline Vec hs71_x_opt() {
    Vec x(4);
    x << 1.0, 4.7429994, 3.8211503, 1.3794082;
    return x;
}

/// Rosenbrock in the disk x1^2 + x2^2 <= r^2 (box [-1.5, 1.5]^2). For r^2 < 2 the unconstrained
/// minimum (1, 1) is cut off and the optimum lies on the circle: rosenbrock_disk_optimum() finds
/// it by a 1-D search on the circle, independently of any optimizer.
inline std::unique_ptr<AnalyticProblem> make_rosenbrock_disk(double radius_squared) {
    auto p = std::make_unique<AnalyticProblem>(2, rosenbrock, rosenbrock_gradient);
    p->box.lower = Vec::Constant(2, -1.5);
    p->box.upper = Vec::Constant(2, 1.5);
    std::vector<LambdaConstraints::Entry> c;
    c.push_back({"x1^2 + x2^2 <= r^2", [radius_squared](const Vec& x) { return x.squaredNorm() - radius_squared; },
                 [](const Vec& x) { return Vec(2.0 * x); }});
    p->extra = std::make_unique<LambdaConstraints>(std::move(c));
    return p;
}

/// Minimum of Rosenbrock on the circle of radius r (angles in [0, pi/2], where it lies for r <= 1.4):
/// dense sampling, then golden-section refinement to ~1e-12 in the angle.
inline Vec rosenbrock_disk_optimum(double radius) {
    auto on_circle = [radius](double phi) {
        Vec x(2);
        x << radius * std::cos(phi), radius * std::sin(phi);
        return x;
    };
    const double pi = 3.14159265358979323846;
    double best = 0, best_f = std::numeric_limits<double>::infinity();
    for (int i = 0; i <= 20000; ++i) {
        const double phi = 0.5 * pi * i / 20000;
        const double f = rosenbrock(on_circle(phi));
        if (f < best_f) best_f = f, best = phi;
    }
    double a = best - 0.5 * pi / 20000, b = best + 0.5 * pi / 20000;
    const double golden = 0.5 * (std::sqrt(5.0) - 1.0);
    while (b - a > 1e-13) {
        const double c = b - golden * (b - a), d = a + golden * (b - a);
        if (rosenbrock(on_circle(c)) < rosenbrock(on_circle(d))) b = d; else a = c;
    }
    return on_circle(0.5 * (a + b));
}

}  // namespace flexloc::testing
