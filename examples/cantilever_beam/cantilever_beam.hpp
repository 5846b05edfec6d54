// Example structure plugin: a cantilever (clamped-free) Euler-Bernoulli beam by assumed modes
// (Rayleigh-Ritz, thesis Sec. 2.2 and 6.1), point actuator/sensor pairs and point disturbances.
// Built outside flexloc against the installed SDK (docs/writing-plugins.md).
#pragma once

#include <flexloc/options.hpp>
#include <flexloc/structure.hpp>

#include <vector>

namespace cantilever {

struct Spec {
    double length = 1.0, EI = 1.0, rhoA = 1.0, damping = 0.01;
    int modes = 4;   ///< modes kept
    int basis = 8;   ///< Ritz functions (xi^2 ... xi^(basis+1)), basis >= modes
    std::vector<double> pairs;         ///< start positions of the pairs [m]
    std::vector<double> disturbances;  ///< positions of the point disturbances [m]
};

/// The [structure] keys, bound to the members of Spec (its initializers are the defaults).
flexloc::Options<Spec> spec_options();
/// The one key of each [[actuator]] and [[disturbance]].
struct Point {
    double position = 0.0;  ///< [m] from the clamp
};
flexloc::Options<Point> point_options();
/// Reads the validated config sections and checks what the declarations cannot.
Spec spec_from_setup(const flexloc::StructureSetup& setup);

class CantileverBeam : public flexloc::StructureModel {
public:
    explicit CantileverBeam(Spec spec);

    std::vector<std::string> design_variables() const override;
    flexloc::Vec initial_design() const override;
    flexloc::Bounds design_bounds() const override;
    flexloc::ModalPlant modal_plant(const flexloc::Vec& x, bool derivatives) const override;

    /// Mass-normalized mode r (0-based) and its slope at s in [0, L].
    double shape(int r, double s) const;
    double slope(int r, double s) const;
    const flexloc::Vec& omega() const { return omega_; }

private:
    Spec spec_;
    flexloc::Vec omega_;  ///< natural frequencies of the kept modes [rad/s]
    flexloc::Mat ritz_;   ///< basis x modes: coefficients of each mode in xi^(j+2), j = 0..basis-1
};

}  // namespace cantilever
