// Modal analysis of a finite-element model with exact design sensitivities (thesis Sec. 2.1.2,
// 5.5; DESIGN.md §2 for the corrected (5.5)).
//
// Given K(x), M(x) on the free DOFs and their derivatives with respect to each design variable,
// it returns the first N natural frequencies and the modal participations P = Phi' C of a set of
// "observation" vectors C (unit vectors at pair / disturbance nodes, PZT coupling vectors, ...),
// with Phi the mass-normalized modes (Phi' M Phi = I). C mostly does not depend on x (point
// loads stay on their node, Sec. 5.2); where it does (a PZT coupling vector over elements that a
// disturbance line splits), d_observation carries dC/dx.
//
// Derivatives: d(w_r^2) = phi_r' (dK - w_r^2 dM) phi_r (5.3), and d(phi_r) either by the full
// modal expansion of the dense problem (all n modes, never truncated) or by Nelson's method
// on the sparse path. Nearly repeated eigenvalues make the individual d(phi_r) undefined: by
// default that is reported as a NumericalError("repeated_eigenvalues") naming the modes; with
// RepeatedModes::degenerate_pair the degenerate-pair method is used instead (see ModalOptions).
#pragma once

#include "flexloc/types.hpp"

#include <Eigen/SparseCore>

#include <string>
#include <vector>

namespace flexloc::fe {

using SparseMatrix = Eigen::SparseMatrix<double>;

/// The discretized structure on its free DOFs.
struct FeSystem {
    SparseMatrix stiffness;                 ///< K (symmetric positive semi-definite)
    SparseMatrix mass;                      ///< M (symmetric positive definite)
    std::vector<SparseMatrix> d_stiffness;  ///< dK/dx_k, one per design variable (or empty)
    std::vector<SparseMatrix> d_mass;       ///< dM/dx_k
    Mat observation;                        ///< n_dof x m: the vectors c whose participations Phi' c are wanted
    std::vector<Mat> d_observation;         ///< dC/dx_k (empty: C does not depend on x)
    /// A smooth field u_ref sampled at the DOFs (values and slopes): each mode's sign is chosen so
    /// that phi' M u_ref > 0. A physical field keeps the rule stable as the mesh moves, so finite
    /// differences of participations compare like with like. Empty: a generic fixed vector.
    Vec sign_reference;
};

enum class EigenPath { automatic, dense, sparse };

using Triplets = std::vector<Eigen::Triplet<double>>;

/// Fills K, M and their derivatives (n x n) of `system` from assembly triplets.
inline void set_system_matrices(FeSystem& system, Eigen::Index n, const Triplets& k, const Triplets& m,
                                const std::vector<Triplets>& dk, const std::vector<Triplets>& dm) {
    system.stiffness.resize(n, n);
    system.stiffness.setFromTriplets(k.begin(), k.end());
    system.mass.resize(n, n);
    system.mass.setFromTriplets(m.begin(), m.end());
    for (std::size_t j = 0; j < dk.size(); ++j) {
        SparseMatrix dK(n, n), dM(n, n);
        dK.setFromTriplets(dk[j].begin(), dk[j].end());
        dM.setFromTriplets(dm[j].begin(), dm[j].end());
        system.d_stiffness.push_back(std::move(dK));
        system.d_mass.push_back(std::move(dM));
    }
}

/// What to do with (nearly) repeated eigenvalues among the retained modes when derivatives are asked for.
enum class RepeatedModes {
    refuse,           ///< NumericalError("repeated_eigenvalues") naming the modes and their gap
    /// Degenerate-pair method (Nelson/Dailey for repeated roots): inside each cluster the basis is
    /// rotated to the eigenvectors of G_k = Phi_c' (dK_k - lambda dM_k) Phi_c, the "adjacent"
    /// eigenvectors that the modes of x + t e_k tend to as t -> 0. Eigenvalue derivatives (the
    /// eigenvalues of G_k) and the mode-shape components outside the cluster are exact; the rotation
    /// rate inside the cluster needs second derivatives of K and M and is left out (set to the
    /// M-orthonormality part only). So the result is exact for every quantity invariant to a
    /// rotation of the modes within the cluster (e.g. an H2 norm with exact Riccati solutions), not
    /// for one built mode by mode. Refused when the design variables split the cluster in different
    /// bases (the G_k do not commute): then no single basis serves all of them.
    degenerate_pair,
};

struct ModalOptions {
    EigenPath path = EigenPath::automatic;
    int dense_limit = 400;               ///< automatic: dense solver up to this many DOFs (faster there; measured, see README)
    double repeated_tolerance = 1e-7;    ///< relative gap |w_i^2 - w_j^2| / w_j^2 below which modes count as repeated
    RepeatedModes repeated = RepeatedModes::refuse;
};

struct ModalResult {
    Vec omega;                          ///< N natural frequencies [rad/s], ascending
    std::vector<Vec> d_omega;           ///< d omega / d x_k
    Mat participation;                  ///< N x m: Phi' C
    std::vector<Mat> d_participation;   ///< d(Phi' C)/d x_k
    Mat modes;                          ///< n_dof x N mass-normalized mode shapes (sign fixed, see .cpp)
    bool used_sparse = false;
    /// Clusters handled by the degenerate-pair method, e.g. "modes 7-8 (relative gap 3.1e-16)".
    std::vector<std::string> degenerate_clusters;
};

/// The first `modes` modes. Throws ConfigError-free NumericalErrors: "too_few_dofs" when the model
/// has fewer DOFs than modes, "eigen_solver_failed", "zero_frequency" (singular K: rigid-body or
/// mechanism modes), "repeated_eigenvalues" (derivatives only).
ModalResult modal_analysis(const FeSystem& system, int modes, bool derivatives, const ModalOptions& options = {});

}  // namespace flexloc::fe
