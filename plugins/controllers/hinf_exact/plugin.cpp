#include "hinf.hpp"

#include "flexloc/plugin.hpp"

namespace {

class HinfExact final : public flexloc::ControllerObjective {
public:
    explicit HinfExact(const flexloc::ParameterSet& set) : p_(flexloc::hinf::read_parameters(set)) {}
    flexloc::Evaluation evaluate(const flexloc::EvaluationContext& c, const flexloc::EvaluationRequest& r) const override {
        return flexloc::hinf::evaluate(c.plant, flexloc::hinf::Method::exact, p_, r);
    }

private:
    flexloc::hinf::Parameters p_;
};

flexloc::PluginDescriptor describe() {
    flexloc::PluginDescriptor d;
    d.info.name = "hinf_exact";
    d.info.kind = flexloc::PluginKind::controller;
    d.info.version = "1.0";
    d.info.description = "Central H-infinity controller (4.25) from the exact AREs (4.23)-(4.24) (SLICOT SB02OD) at gamma = gamma_factor * gamma_min; J = closed-loop H2^2";
    d.info.parameters = flexloc::hinf::parameter_specs(1.01);
    d.create_controller = [](const flexloc::ParameterSet& s) { return std::make_unique<HinfExact>(s); };
    return d;
}

}  // namespace

FLEXLOC_PLUGIN(describe)
