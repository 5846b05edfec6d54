// ConstraintSetups of hand-computable layouts for the constraint plugins' tests (header only).
#pragma once

#include "flexloc/plugin.hpp"

#include <string>
#include <vector>

namespace flexloc::testing {

/// A plate Lx x Ly with `pairs` PZT patches of size lx x ly (design variables pair<i>.x,
/// pair<i>.y, corner coordinates) and disturbances at the given points, described the way a
/// structure plugin would ([structure] length, [[actuator]] size, [[disturbance]] position).
inline ConstraintSetup plate_setup(double Lx, double Ly, int pairs, double lx, double ly,
                                   const std::vector<std::vector<double>>& disturbances) {
    ConstraintSetup s;
    s.parameters = ParameterSet("constraints[1]", {});
    s.structure.structure = ParameterSet("structure", {});
    s.structure.structure.set("length", std::vector<double>{Lx, Ly});
    for (int i = 1; i <= pairs; ++i) {
        s.variables.push_back("pair" + std::to_string(i) + ".x");
        s.variables.push_back("pair" + std::to_string(i) + ".y");
        ParameterSet pair("actuator[" + std::to_string(i) + "]", {});
        pair.set("type", std::string("patch"));
        pair.set("size", std::vector<double>{lx, ly});
        s.structure.pairs.push_back(pair);
    }
    for (std::size_t k = 0; k < disturbances.size(); ++k) {
        ParameterSet d("disturbance[" + std::to_string(k + 1) + "]", {});
        d.set("position", disturbances[k]);
        s.structure.disturbances.push_back(d);
    }
    return s;
}

/// A beam of length L with `pairs` patches of length l (variables pair<i>.x).
inline ConstraintSetup beam_setup(double L, int pairs, double l, const std::vector<double>& disturbances) {
    ConstraintSetup s;
    s.parameters = ParameterSet("constraints[1]", {});
    s.structure.structure = ParameterSet("structure", {});
    s.structure.structure.set("length", L);
    for (int i = 1; i <= pairs; ++i) {
        s.variables.push_back("pair" + std::to_string(i) + ".x");
        ParameterSet pair("actuator[" + std::to_string(i) + "]", {});
        pair.set("size", std::vector<double>{l});
        s.structure.pairs.push_back(pair);
    }
    for (double d : disturbances) {
        ParameterSet dist("disturbance", {});
        dist.set("position", d);
        s.structure.disturbances.push_back(dist);
    }
    return s;
}

}  // namespace flexloc::testing
