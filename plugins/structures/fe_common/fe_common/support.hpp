// Options shared by the FE structures: a beam end or a plate edge is simply supported, clamped or
// free, and the eigen solver keys; the config names them the same way in both plugins.
#pragma once

#include "fe_common/modal_analysis.hpp"
#include "flexloc/options.hpp"

#include <string>

namespace flexloc::fe {

enum class Support { free, simply_supported, clamped };

/// A `simply_supported` / `clamped` / `free` key filling `member` (its initializer is the default).
template <class T>
typename Options<T>::Option support_option(Options<T>& o, std::string name, Support T::*member, std::string description) {
    return o.choice(std::move(name), member,
                    {{"simply_supported", Support::simply_supported}, {"clamped", Support::clamped}, {"free", Support::free}},
                    std::move(description));
}

/// `modes` and `damping`, filling the members modes and damping of P (BeamConfig, PlateConfig).
template <class P>
void add_modes_options(Options<P>& o) {
    o.integer("modes", &P::modes, "number of modes N kept in the modal plant").at_least(1);
    o.real("damping", &P::damping, "", "modal damping ratio zeta of every mode").above(0.0);
}

/// The `type` key of an [[actuator]]: "point" or "patch", filling the member is_patch of P.
template <class P>
void add_pair_type_option(Options<P>& o) {
    o.choice("type", &P::is_patch, {{"point", false}, {"patch", true}},
             "point force/rate sensor, or a PZT patch pair (actuator on top, sensor below)");
}

/// The keys of a PZT patch pair both structures have, on a struct P with the members thickness,
/// rho, e31, eps33 and lever_arm (BeamPatch, PlatePatch).
template <class P>
void add_pzt_options(Options<P>& o) {
    o.real("patch_thickness", &P::thickness, "m", "patch thickness h_p").above(0.0);
    o.real("patch_rho", &P::rho, "kg/m^3", "patch density").above(0.0);
    o.real("e31", &P::e31, "C/m^2", "piezoelectric coupling e31");
    o.real("eps33", &P::eps33, "F/m", "permittivity eps33").above(0.0);
    o.real("lever_arm", &P::lever_arm, "m",
           "lever arm of the PZT moment, multiplies K_uphi only (the thesis omits it: 1 reproduces it); "
           "0: (thickness + patch_thickness) / 2")
        .at_least(0.0);
}

/// `eigen_solver` and `dense_limit` (both structures; plate_fe adds `repeated_modes`).
Options<ModalOptions> eigen_solver_options();

}  // namespace flexloc::fe
