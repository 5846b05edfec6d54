#include "coprime.hpp"

#include "flexloc/plugin.hpp"

namespace {

class CoprimeExact final : public flexloc::ControllerObjective {
public:
    explicit CoprimeExact(const flexloc::ParameterSet& set) : p_(flexloc::coprime::read_parameters(set)) {}
    flexloc::Evaluation evaluate(const flexloc::EvaluationContext& c, const flexloc::EvaluationRequest& r) const override {
        return flexloc::coprime::evaluate(c.plant, p_, flexloc::coprime::AreSolution::exact, r);
    }

private:
    flexloc::coprime::Parameters p_;
};

flexloc::PluginDescriptor describe() {
    flexloc::PluginDescriptor d;
    d.info.name = "coprime_exact";
    d.info.kind = flexloc::PluginKind::controller;
    d.info.version = "1.0";
    d.info.description = "Coprime controller (4.77) with the AREs (4.9)-(4.10) solved exactly (SLICOT), ARE derivatives (5.28)-(5.29); J = closed-loop H2^2";
    d.info.parameters = flexloc::coprime::parameter_specs();
    d.create_controller = [](const flexloc::ParameterSet& s) {
        return std::make_unique<CoprimeExact>(s);
    };
    return d;
}

}  // namespace

FLEXLOC_PLUGIN(describe)
