#include "h2_optimal.hpp"

#include "flexloc/plugin.hpp"

namespace {

class H2Optimal final : public flexloc::ControllerObjective {
public:
    explicit H2Optimal(flexloc::h2_optimal::Parameters p) : p_(p) {}
    flexloc::Evaluation evaluate(const flexloc::EvaluationContext& c, const flexloc::EvaluationRequest& r) const override {
        return flexloc::h2_optimal::evaluate(c.plant, p_.gradient, r);
    }

private:
    flexloc::h2_optimal::Parameters p_;
};

flexloc::PluginDescriptor describe() {
    return flexloc::controller_plugin<H2Optimal>(
        "h2_optimal", "1.0",
        "H2-optimal output-feedback controller (two AREs, H2/LQG synthesis): J = the smallest closed-loop H2^2 of any LTI "
        "controller at the placement",
        flexloc::h2_optimal::options());
}

}  // namespace

FLEXLOC_PLUGIN(describe)
