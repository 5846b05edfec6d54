// Memory estimate of one FE model evaluation from its config alone, before anything is built
// (issue 14 item 3): the beam_fe and plate_fe configs refuse, with a ConfigError naming the key,
// a model that cannot fit (flexloc/model_size.hpp).
#pragma once

#include "flexloc/structure.hpp"

#include <string>

namespace flexloc::fe {

/// Upper estimate of a 1-D mesh's element count: every span between neighbouring pins is cut into
/// ceil(span / h) elements, so at most base_elements + pins + 1 elements in all (mesh1d.hpp).
double mesh_elements_bound(double base_elements, double pins);

/// The sizes that drive the memory of an evaluation with derivatives (modal_analysis.hpp).
struct FeModelSize {
    double elements = 0.0;            ///< finite elements
    double dofs = 0.0;                ///< degrees of freedom (before supports: an upper estimate)
    int element_dofs = 0;             ///< DOFs of one element (4 beam, 12 plate ACM)
    double row_entries = 0.0;         ///< non-zeros per row of K and M
    double factor_bandwidth = 0.0;    ///< non-zeros per column of a sparse factor of K - sigma M
    double moving_elements = 0.0;     ///< elements whose matrices one design variable changes
    double design_size = 0.0;         ///< design variables
    double pairs = 0.0;               ///< actuator/sensor pairs (one dense coupling vector each)
    double observations = 0.0;        ///< columns of the observation matrix
    double modes = 0.0;               ///< modes kept
    bool dense = false;               ///< the dense eigensolver (all n modes) is used

    /// Bytes of the mesh, K, M and the eigensolver (what elements and modes drive).
    double mesh_bytes() const;
    /// Bytes of what grows with the pairs: coupling vectors, design derivatives, Nelson solves.
    double pair_bytes() const;
    double bytes() const { return mesh_bytes() + pair_bytes(); }
    /// "1e9 elements, 2.7e10 DOFs, 4 design variables, sparse eigensolver"
    std::string describe() const;
};

/// Refuses, before anything is built, a model whose estimate `size` does not fit in memory
/// (flexloc/model_size.hpp): a ConfigError on the last [[actuator]] (at its `position_key`) when
/// the pairs make up most of the estimate, else on `mesh_key` of [structure]. `what` describes
/// the mesh; `pair_fix` and `mesh_fix` say what to reduce.
void require_fe_model_fits(const FeModelSize& size, const StructureSetup& setup, const std::string& what,
                           const std::string& position_key, const std::string& pair_fix, const std::string& mesh_key,
                           const std::string& mesh_fix);

}  // namespace flexloc::fe
