#include "hiramoto.hpp"

#include "coprime.hpp"

#include "flexloc/modal.hpp"
#include "flexloc/weights.hpp"

namespace flexloc::hiramoto {

Options<Parameters> options() {
    Options<Parameters> o;
    coprime::add_alpha_beta(o);
    o.choice("evaluate_on", &Parameters::evaluate_on,
             {{"weighted_plant", EvaluateOn::weighted_plant}, {"design_plant", EvaluateOn::design_plant}},
             "plant J is evaluated on: weighted_plant (the case's weights and damping) or design_plant (Hiramoto's: "
             "undamped, unweighted, z = [u; e])");
    return o;
}

namespace {
ModalPlant undamped(const ModalPlant& modal) {
    ModalPlant m = modal;
    m.zeta.setZero();
    return m;
}
}  // namespace

ControllerMatrices controller(const ModalPlant& modal, const Parameters& p) {
    // Collocated rate sensors: C2 = B2' Omega^2, so B2 B2' Omega^2 = B2 C2 and C_Ka = C2.
    const ModalStateSpace m = first_modal_form(undamped(modal));
    const double b2 = p.beta * p.beta;
    const double ca = p.alpha * (2.0 * b2 - 1.0) / (1.0 - b2);  // (4.15)
    const double cb = p.alpha * b2 / (1.0 - b2);                // (4.16)
    ControllerMatrices K;
    K.AK.value = m.A.value + ca * m.B2.value * m.C2.value;
    K.BK.value = -cb * m.B2.value;  // the generalized plant measures y = -rate
    K.CK.value = p.alpha * m.C2.value;  // K_inf = alpha K_a, (4.17)
    for (size_t k = 0; k < m.A.d.size(); ++k) {
        K.AK.d.push_back(m.A.d[k] + ca * (m.B2.d[k] * m.C2.value + m.B2.value * m.C2.d[k]));
        K.BK.d.push_back(-cb * m.B2.d[k]);
        K.CK.d.push_back(p.alpha * m.C2.d[k]);
    }
    return K;
}

Evaluation evaluate(const EvaluationContext& context, const Parameters& p, const EvaluationRequest& request) {
    const ControllerMatrices K = controller(context.modal, p);
    if (p.evaluate_on == EvaluateOn::weighted_plant)
        return evaluate_closed_loop(close_loop(context.plant, K), request);
    // Hiramoto's formulation: the undamped plant, unit weights on d, u and e, no sensor noise.
    const ModalPlant& modal = context.modal;
    SignalWeights w;
    w.disturbance.assign(modal.disturbance_input.value.cols(), TransferFunction{{1.0}, {1.0}});
    w.sensor_noise.assign(modal.sensor_output.value.rows(), TransferFunction{{0.0}, {1.0}});
    w.error.assign(modal.error_output.value.rows(), TransferFunction{{1.0}, {1.0}});
    w.control.assign(modal.control_input.value.cols(), TransferFunction{{1.0}, {1.0}});
    const GeneralizedPlant design = TransferFunctionWeighting(w).generalized_plant(undamped(modal));
    return evaluate_closed_loop(close_loop(design, K), request);
}

}  // namespace flexloc::hiramoto
