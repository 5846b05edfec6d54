#include "factory.hpp"

#include "pzt_constraints.hpp"

#include <fmt/format.h>

namespace flexloc::constraints {
Options<LinearOptions> linear_options() {
    Options<LinearOptions> o;
    o.real_list("A", &LinearOptions::A, "", "m x n coefficients, row-major (n = number of design variables)").required();
    o.real_list("b", &LinearOptions::b, "", "m right-hand sides of A x <= b").required();
    return o;
}
std::unique_ptr<ConstraintSet> make_linear(const ConstraintSetup& setup) {
    const ParameterSet& ps = setup.parameters;
    const LinearOptions o = linear_options().read(ps);
    const auto& a = o.A;
    const auto& b = o.b;
    const int n = static_cast<int>(setup.variables.size());
    const int m = static_cast<int>(b.size());
    if (m == 0) throw ps.error("b", "is empty", "give one right-hand side per inequality");
    if (static_cast<int>(a.size()) != m * n)
        throw ps.error("A", fmt::format("has {} entries but b has {} rows and there are {} design variables ({})",
                                        a.size(), m, n, m * n),
                       "write A row-major with one coefficient per design variable and row");
    Mat A(m, n);
    Vec rhs(m);
    std::vector<std::string> names;
    for (int r = 0; r < m; ++r) {
        std::string text;
        for (int k = 0; k < n; ++k) {
            A(r, k) = a[r * n + k];
            if (A(r, k) != 0.0)
                text += fmt::format("{}{:+g} {}", text.empty() ? "" : " ", A(r, k), setup.variables[k]);
        }
        rhs[r] = b[r];
        names.push_back(fmt::format("linear[{}]: {} <= {:g}", r + 1, text.empty() ? "0" : text, b[r]));
    }
    return std::make_unique<LinearInequalities>(A, rhs, names);
}
}  // namespace flexloc::constraints
