#include "mnrd.hpp"

#include "flexloc/plugin.hpp"

namespace {

class Mnrd final : public flexloc::ControllerObjective {
public:
    explicit Mnrd(flexloc::mnrd::Parameters p) : p_(p) {}
    // T_zw is computed from the generalized plant as assembled (Sec. 4.1.5: "without converting
    // the global plant into modal form"); it does not depend on the realization.
    bool needs_block_diagonal_plant() const override { return false; }
    flexloc::Evaluation evaluate(const flexloc::EvaluationContext& c, const flexloc::EvaluationRequest& r) const override {
        return flexloc::mnrd::evaluate(c.plant, p_, r);
    }

private:
    flexloc::mnrd::Parameters p_;
};

flexloc::PluginDescriptor describe() {
    return flexloc::controller_plugin<Mnrd>("mnrd", "1.0",
                                           "MNRD optimistic values (Sec. 4.1.4-4.1.5): J = optimistic H2^2 (4.59) or H-inf value (4.58) of T_zw = P11 - P12 P12^+ P11 P21^+ P21",
                                           flexloc::mnrd::options());
}

}  // namespace

FLEXLOC_PLUGIN(describe)
