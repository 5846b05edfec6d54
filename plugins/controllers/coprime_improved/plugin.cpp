#include "coprime.hpp"

#include "flexloc/plugin.hpp"

namespace {

class CoprimeImproved final : public flexloc::ControllerObjective {
public:
    explicit CoprimeImproved(flexloc::coprime::Parameters p) : p_(p) {}
    flexloc::Evaluation evaluate(const flexloc::EvaluationContext& c, const flexloc::EvaluationRequest& r) const override {
        return flexloc::coprime::evaluate(c.plant, p_, flexloc::coprime::AreSolution::diagonal, r);
    }
    std::string instability_hint() const override { return flexloc::coprime::instability_hint(); }

private:
    flexloc::coprime::Parameters p_;
};

flexloc::PluginDescriptor describe() {
    return flexloc::controller_plugin<CoprimeImproved>("coprime_improved", "1.0",
                                           "Improved coprime controller (Sec. 4.2): diagonal AREs (4.71)-(4.72), controller (4.77); J = closed-loop H2^2",
                                           flexloc::coprime::options());
}

}  // namespace

FLEXLOC_PLUGIN(describe)
