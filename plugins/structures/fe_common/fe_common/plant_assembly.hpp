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

/// The layout beam_fe and plate_fe share: every pair is an actuator, a collocated sensor and a
/// performance output (its deflection, "w(pair1)"), then every disturbance's deflection;
/// `where(d)` gives a disturbance's location for its label ("d1@0.35", "d1@(1.2,1.92)").
template <class Pairs, class Disturbances, class Where>
PlantLayout collocated_layout(const Pairs& pairs, const Disturbances& disturbances, double damping, Where where) {
    PlantLayout layout;
    layout.pairs = static_cast<int>(pairs.size());
    layout.disturbances = static_cast<int>(disturbances.size());
    layout.errors = layout.pairs + layout.disturbances;
    layout.damping = damping;
    for (const auto& p : pairs) {
        layout.pair_labels.push_back(p.label);
        layout.error_labels.push_back("w(" + p.label + ")");
    }
    for (const auto& d : disturbances) {
        layout.disturbance_labels.push_back(d.label + "@" + where(d));
        layout.error_labels.push_back("w(" + d.label + ")");
    }
    return layout;
}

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
