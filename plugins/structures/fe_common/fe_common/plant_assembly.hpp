// Turns a ModalResult into the SDK's ModalPlant (Sec. 2.4, (2.46)): the observation matrix of the
// FeSystem is laid out as [L_u (n_u columns) | L_w (n_d) | C_zq' (n_e)], so that
//   control_input = Phi' L_u, disturbance_input = Phi' L_w, error_output = C_zq Phi,
// and the collocated rate sensor gives sensor_output = control_input' (C_yv = L_u', Sec. 2.4).
#pragma once

#include "fe_common/modal_analysis.hpp"
#include "flexloc/structure.hpp"

#include <string>
#include <vector>

namespace flexloc::fe {

struct PlantLayout {
    int pairs = 0;         ///< n_u
    int disturbances = 0;  ///< n_d
    int errors = 0;        ///< n_e
    double damping = 0.0;  ///< zeta of every mode
    std::vector<std::string> pair_labels, disturbance_labels, error_labels;
};

inline ModalPlant to_modal_plant(const ModalResult& modal, const PlantLayout& layout) {
    ModalPlant plant;
    const int N = static_cast<int>(modal.omega.size());
    const int nu = layout.pairs, nd = layout.disturbances, ne = layout.errors;
    plant.omega.value = modal.omega;
    plant.omega.d = modal.d_omega;
    plant.zeta = Vec::Constant(N, layout.damping);
    plant.control_input.value = modal.participation.leftCols(nu);
    plant.disturbance_input.value = modal.participation.middleCols(nu, nd);
    plant.error_output.value = modal.participation.middleCols(nu + nd, ne).transpose();
    plant.sensor_output.value = plant.control_input.value.transpose();
    for (const Mat& dp : modal.d_participation) {
        plant.control_input.d.push_back(dp.leftCols(nu));
        plant.disturbance_input.d.push_back(dp.middleCols(nu, nd));
        plant.error_output.d.push_back(dp.middleCols(nu + nd, ne).transpose());
        plant.sensor_output.d.push_back(dp.leftCols(nu).transpose());
    }
    plant.pair_labels = layout.pair_labels;
    plant.disturbance_labels = layout.disturbance_labels;
    plant.error_labels = layout.error_labels;
    return plant;
}

}  // namespace flexloc::fe
