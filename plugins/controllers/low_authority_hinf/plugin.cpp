#include "hinf.hpp"

#include "flexloc/plugin.hpp"

namespace {

class LowAuthorityHinf final : public flexloc::ControllerObjective {
public:
    explicit LowAuthorityHinf(flexloc::hinf::Parameters p) : p_(p) {}
    flexloc::Evaluation evaluate(const flexloc::EvaluationContext& c, const flexloc::EvaluationRequest& r) const override {
        return flexloc::hinf::evaluate(c.plant, flexloc::hinf::Method::diagonal, p_, r);
    }

private:
    flexloc::hinf::Parameters p_;
};

flexloc::PluginDescriptor describe() {
    return flexloc::controller_plugin<LowAuthorityHinf>("low_authority_hinf", "1.0",
                                           "Low-authority H-infinity controller (Sec. 4.3): scaling (4.78)-(4.82), diagonal AREs (4.83)-(4.84), central controller (4.25)/(4.85); J = closed-loop H2^2",
                                           flexloc::hinf::options());
}

}  // namespace

FLEXLOC_PLUGIN(describe)
