// flexloc SDK: modal state-space building blocks (Sec. 2.4-2.6, 4.2).
#pragma once

#include "flexloc/parameters.hpp"
#include "flexloc/plant.hpp"
#include "flexloc/structure.hpp"

#include <vector>

namespace flexloc {

/// The physical plant in first modal form (2.50): A_m, B_m1 (disturbances), B_m2 (controls),
/// C_m1 (displacement performance outputs), C_m2 (rate sensors), with derivatives.
/// The D matrices of a structure are zero.
struct ModalStateSpace {
    DMat A, B1, B2, C1, C2;
};

/// First modal form of a modal plant (2.47)-(2.50); conventions in docs/design.md, "Conventions".
ModalStateSpace first_modal_form(const ModalPlant& plant);

/// Real modal realization of a stable SISO transfer function: real poles as 1x1 states,
/// complex pairs as 2x2 blocks [0 w; -w -2 zeta w] with the input on the second state.
/// Throws NumericalError("weight_repeated_poles"), ("weight_unstable"), ("weight_improper").
StateSpace realize_modal(const TransferFunction& tf);

/// The modal blocks of a realization made by realize_modal (1x1 or 2x2, in state order).
std::vector<ModalBlock> modal_blocks_of(const Mat& A, BlockOrigin origin, int channel, int offset);

/// Block diagonalization of Thm 2.6.1 without eigenvectors (docs/design.md): A_g is block
/// triangular (weight states -> plant -> error-filter states), so x = T x_g with T unit block
/// triangular from Sylvester equations per block pair, A = T A_g T^-1 = blockdiag, B = T B_g,
/// C = C_g T^-1. Derivatives follow from differentiated Sylvester equations.
/// Throws NumericalError("repeated_eigenvalues") when two coupled blocks share an eigenvalue.
GeneralizedPlant block_diagonalize(const GeneralizedPlant& plant);
/// The same, transforming `plant` in place (SDK 3.2): no copy of its n_x derivative matrices
/// when the caller no longer needs the plant as it was.
GeneralizedPlant block_diagonalize(GeneralizedPlant&& plant);

/// Diagonal Gramian entries of a block-diagonal plant (4.61)-(4.62), Lemma 4.2.2, one per state:
/// 2x2 block: ||B_i||_F^2 / (4 zeta w) for both states; 1x1 block a: -b b' / (2 a).
/// `controllability` = true uses the rows of `B` (n x m); false uses the columns of `B` read as
/// C (p x n). Derivatives are propagated when the input has them.
DVec diagonal_gramian(const GeneralizedPlant& plant, const DMat& B_or_C, bool controllability);

}  // namespace flexloc
