// flexloc SDK: state-space values that cross the interfaces (Sec. 2.4-2.6).
#pragma once

#include "flexloc/types.hpp"

#include <string>
#include <vector>

namespace flexloc {

/// Where a modal block of the generalized plant comes from.
enum class BlockOrigin { physical, disturbance_weight, error_weight, control_weight, noise_weight };

/// One diagonal block (1x1 real pole or 2x2 first-modal-form pair) of a block-diagonal A.
struct ModalBlock {
    int offset = 0;  ///< first state index
    int size = 1;    ///< 1 or 2
    BlockOrigin origin = BlockOrigin::physical;
    int channel = 0; ///< mode number (physical) or weighted channel index
};

/// x' = A x + B1 w + B2 u,  z = C1 x + D11 w + D12 u,  y = C2 x + D21 w + D22 u.
/// Each matrix carries its derivatives with respect to the design vector.
struct GeneralizedPlant {
    DMat A, B1, B2, C1, C2, D11, D12, D21, D22;

    /// Diagonal blocks in state order. For a block-diagonalized plant (Thm 2.6.1) A is exactly
    /// blockdiag of these; otherwise they list the blocks of the subsystems.
    std::vector<ModalBlock> blocks;
    bool block_diagonal = false;
    int physical_states = 0;  ///< 2 N: the physical modes come first

    std::vector<std::string> w_labels, z_labels, u_labels, y_labels;

    int states() const { return static_cast<int>(A.value.rows()); }
    int design_size() const { return static_cast<int>(A.d.size()); }
};

/// The names of the plant's states in order, for tables and exports: "mode1.q", "mode1.v" (a
/// physical mode's q and v = qdot/omega, first modal form), "W_dist1" (a 1x1 weight state),
/// "W_er1.a", "W_er1.b" (a 2x2 weight block), likewise W_in, W_sn with the channel number; "x<i>"
/// for a state no block describes.
std::vector<std::string> state_labels(const GeneralizedPlant& plant);

/// A constant state-space system x' = A x + B u, y = C x + D u.
struct StateSpace {
    Mat A, B, C, D;
};

/// A closed loop x_c' = A_c x_c + B_c w, z = C_c x_c + D_c w (4.75)-(4.76).
struct ClosedLoop {
    Mat A, B, C, D;
};

}  // namespace flexloc
