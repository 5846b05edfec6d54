#include "coprime.hpp"

#include "flexloc/plugin.hpp"

namespace {

class CoprimeExact final : public flexloc::ControllerObjective {
public:
    explicit CoprimeExact(flexloc::coprime::Parameters p) : p_(p) {}
    flexloc::Evaluation evaluate(const flexloc::EvaluationContext& c, const flexloc::EvaluationRequest& r) const override {
        return flexloc::coprime::evaluate(c.plant, p_, flexloc::coprime::AreSolution::exact, r);
    }
    std::string instability_hint() const override { return flexloc::coprime::instability_hint(); }

private:
    flexloc::coprime::Parameters p_;
};

flexloc::PluginDescriptor describe() {
    return flexloc::controller_plugin<CoprimeExact>("coprime_exact", "1.0",
                                           "Coprime controller (4.77) with the AREs (4.9)-(4.10) solved exactly (SLICOT), ARE derivatives (5.28)-(5.29); J = closed-loop H2^2",
                                           flexloc::coprime::options());
}

}  // namespace

FLEXLOC_PLUGIN(describe)
