#include "hinf.hpp"

#include "flexloc/plugin.hpp"

namespace {

class HinfExact final : public flexloc::ControllerObjective {
public:
    explicit HinfExact(flexloc::hinf::Parameters p) : p_(p) {}
    flexloc::Evaluation evaluate(const flexloc::EvaluationContext& c, const flexloc::EvaluationRequest& r) const override {
        return flexloc::hinf::evaluate(c.plant, flexloc::hinf::Method::exact, p_, r);
    }

private:
    flexloc::hinf::Parameters p_;
};

flexloc::PluginDescriptor describe() {
    return flexloc::controller_plugin<HinfExact>("hinf_exact", "1.0",
                                           "Central H-infinity controller (4.25) from the exact AREs (4.23)-(4.24) (SLICOT SB02OD) at gamma = gamma_factor * gamma_min; J = closed-loop H2^2",
                                           flexloc::hinf::options());
}

}  // namespace

FLEXLOC_PLUGIN(describe)
