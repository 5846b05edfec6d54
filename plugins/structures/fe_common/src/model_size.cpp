#include "fe_common/model_size.hpp"

#include "flexloc/errors.hpp"
#include "flexloc/model_size.hpp"

#include <fmt/format.h>

#include <algorithm>

namespace flexloc::fe {

namespace {
constexpr double kDouble = 8.0;     // bytes of a value
constexpr double kTriplet = 16.0;   // (row, col, value) during assembly
constexpr double kSparse = 12.0;    // value + row index of a compressed entry

// A count as a whole number up to a million, then in exponent form (1e+09).
std::string count_text(double count) { return count < 1e6 ? fmt::format("{:.0f}", count) : fmt::format("{:.3g}", count); }
}  // namespace

double mesh_elements_bound(double base_elements, double pins) { return base_elements + pins + 1.0; }

double FeModelSize::mesh_bytes() const {
    const double per_element = static_cast<double>(element_dofs) * element_dofs;
    const double assembly = 2.0 * elements * per_element * kTriplet;  // K and M triplets
    const double matrices = 4.0 * dofs * row_entries * kSparse;       // K, M, K + M pattern, K - l M
    double eigen = 0.0;
    if (dense) {
        eigen = 6.0 * dofs * dofs * kDouble;  // dense K, M, all eigenvectors and the solver's workspace
    } else {
        const double krylov = std::max(2.0 * modes + 3.0, modes + 21.0);
        // Shift-invert LU and the Nelson LDL' factor, the Krylov basis and the kept modes.
        eigen = 2.0 * dofs * factor_bandwidth * kSparse + dofs * (krylov + modes) * kDouble;
    }
    return assembly + matrices + eigen;
}

double FeModelSize::pair_bytes() const {
    const double per_element = static_cast<double>(element_dofs) * element_dofs;
    const double derivative_matrices = design_size * 2.0 * moving_elements * per_element * (kTriplet + kSparse);
    const double coupling = pairs * (1.0 + design_size) * dofs * kDouble;         // K_uphi and its derivatives
    const double observation = 2.0 * dofs * observations * kDouble;                 // C and Phi'C work
    // Dense path: the expansion coefficients over all n modes, one design variable at a time;
    // sparse path: Nelson's right-hand sides and solutions for every design variable at once.
    const double mode_derivatives = dense ? 3.0 * dofs * modes * kDouble : 3.0 * dofs * design_size * kDouble;
    return derivative_matrices + coupling + observation + mode_derivatives;
}

std::string FeModelSize::describe() const {
    return fmt::format("{} elements, {} DOFs, {} design variables, {} eigensolver", count_text(elements),
                       count_text(dofs), count_text(design_size), dense ? "dense" : "sparse");
}

void require_fe_model_fits(const FeModelSize& size, const StructureSetup& setup, const std::string& what,
                           const std::string& position_key, const std::string& pair_fix, const std::string& mesh_key,
                           const std::string& mesh_fix) {
    if (size.pair_bytes() > size.mesh_bytes() && !setup.pairs.empty()) {
        const std::string problem = model_size_problem(size.bytes(), what);
        if (!problem.empty())
            throw ConfigError(setup.pairs.back().where(position_key), "actuator",
                              fmt::format("{} [[actuator]] entries: {}", setup.pairs.size(), problem), pair_fix);
    }
    require_model_fits(setup.structure, mesh_key, size.bytes(), what, mesh_fix);
}

}  // namespace flexloc::fe
