#include "hiramoto.hpp"

#include "flexloc/plugin.hpp"

namespace {

class Hiramoto final : public flexloc::ControllerObjective {
public:
    explicit Hiramoto(flexloc::hiramoto::Parameters p) : p_(p) {}
    bool needs_block_diagonal_plant() const override { return false; }
    flexloc::Evaluation evaluate(const flexloc::EvaluationContext& c, const flexloc::EvaluationRequest& r) const override {
        return flexloc::hiramoto::evaluate(c, p_, r);
    }
    std::string instability_hint() const override {
        return "a smaller alpha or a larger beta (the design neglects damping and the weights, so it does not "
               "guarantee stability on this plant)";
    }

private:
    flexloc::hiramoto::Parameters p_;
};

flexloc::PluginDescriptor describe() {
    return flexloc::controller_plugin<Hiramoto>("coprime_hiramoto", "1.0",
                                           "Coprime controller of Hiramoto et al. (Lemma 4.1.2, (4.15)-(4.17)): damping neglected, no weights; baseline of Figs. 6.7-6.8",
                                           flexloc::hiramoto::options());
}

}  // namespace

FLEXLOC_PLUGIN(describe)
