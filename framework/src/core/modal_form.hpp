// Internal (not SDK): the first modal form (2.47)-(2.50) written into blocks of larger matrices,
// for the weighting (weights.cpp), which places it in the generalized plant (2.52)-(2.56) and
// so needs neither first_modal_form's own matrices nor their per-direction copies.
#pragma once

#include "flexloc/types.hpp"

namespace flexloc {
struct ModalPlant;
}

namespace flexloc::detail {

/// The checks of first_modal_form (sizes; positive finite frequencies), throwing as it does.
void check_first_modal_form(const ModalPlant& plant);

/// first_modal_form(plant)'s A, B1, B2, C1, C2 (direction < 0) or their derivatives in design
/// direction `direction`, written into A (2N x 2N), B1 (2N x n_d), B2 (2N x n_u), C1 (n_e x 2N) and
/// C2 (n_y x 2N), which must be zero on entry: only the nonzero pattern is written, with the same
/// operations as first_modal_form. The plant must have passed check_first_modal_form.
void write_first_modal_form(const ModalPlant& plant, int direction, Eigen::Ref<Mat> A, Eigen::Ref<Mat> B1,
                            Eigen::Ref<Mat> B2, Eigen::Ref<Mat> C1, Eigen::Ref<Mat> C2);

}  // namespace flexloc::detail
