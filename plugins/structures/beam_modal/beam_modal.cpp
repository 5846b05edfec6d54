#include "beam_modal.hpp"

#include "flexloc/errors.hpp"

#include <fmt/format.h>

#include <cmath>
#include <numbers>
#include <utility>

namespace flexloc::beam_modal {

BeamModal::BeamModal(BeamSpec spec) : spec_(std::move(spec)) {}

std::vector<std::string> BeamModal::design_variables() const {
    std::vector<std::string> names;
    for (size_t i = 0; i < spec_.pairs.size(); ++i) names.push_back(fmt::format("pair{}.x", i + 1));
    return names;
}

Vec BeamModal::initial_design() const {
    return Eigen::Map<const Vec>(spec_.pairs.data(), static_cast<Eigen::Index>(spec_.pairs.size()));
}

Bounds BeamModal::design_bounds() const {
    const auto n = static_cast<Eigen::Index>(spec_.pairs.size());
    const double margin = spec_.edge_margin * spec_.length;
    return {Vec::Constant(n, margin), Vec::Constant(n, spec_.length - margin)};
}

double BeamModal::mode_shape(int i, double xi) const {
    const double L = spec_.length;
    return std::sqrt(2.0 / (spec_.rhoA * L)) * std::sin(i * std::numbers::pi * xi / L);
}

double BeamModal::mode_slope(int i, double xi) const {
    const double L = spec_.length;
    const double k = i * std::numbers::pi / L;
    return std::sqrt(2.0 / (spec_.rhoA * L)) * k * std::cos(k * xi);
}

ModalPlant BeamModal::modal_plant(const Vec& x, bool derivatives) const {
    const int N = spec_.modes;
    const int nu = static_cast<int>(spec_.pairs.size());
    const int nd = static_cast<int>(spec_.disturbances.size());
    if (x.size() != nu)
        throw Error(fmt::format("beam_modal: design vector has {} entries, expected {} (one per pair)", x.size(), nu));
    for (int j = 0; j < nu; ++j)
        if (!(x[j] >= 0.0 && x[j] <= spec_.length))
            throw Error(fmt::format("beam_modal: pair{} at {} m is outside the beam [0, {}] m", j + 1, x[j], spec_.length));
    const int ne = nu + nd;
    const double L = spec_.length;
    ModalPlant p;
    p.omega.value.resize(N);
    for (int i = 0; i < N; ++i) {
        const double ip = (i + 1) * std::numbers::pi;
        p.omega.value[i] = ip * ip * std::sqrt(spec_.EI / (spec_.rhoA * L * L * L * L));
    }
    p.zeta = Vec::Constant(N, spec_.damping);
    p.disturbance_input.value.resize(N, nd);
    p.control_input.value.resize(N, nu);
    p.error_output.value.resize(ne, N);
    for (int i = 0; i < N; ++i) {
        for (int j = 0; j < nd; ++j) p.disturbance_input.value(i, j) = mode_shape(i + 1, spec_.disturbances[j]);
        for (int j = 0; j < nu; ++j) p.control_input.value(i, j) = mode_shape(i + 1, x[j]);
    }
    // Collocated rate sensors: the sensor participation is the actuator's (Lemma 4.1.2).
    p.sensor_output.value = p.control_input.value.transpose();
    p.error_output.value.topRows(nu) = p.control_input.value.transpose();
    p.error_output.value.bottomRows(nd) = p.disturbance_input.value.transpose();
    for (int j = 0; j < nu; ++j) {
        p.pair_labels.push_back(fmt::format("pair{}", j + 1));
        p.error_labels.push_back(fmt::format("w(pair{})", j + 1));
    }
    for (int j = 0; j < nd; ++j) {
        p.disturbance_labels.push_back(fmt::format("d{}", j + 1));
        p.error_labels.push_back(fmt::format("w(d{})", j + 1));
    }
    if (derivatives) {
        // Only pair k's column of L_u (and the rows that copy it) moves with x_k.
        for (int k = 0; k < nu; ++k) {
            p.omega.d.push_back(Vec::Zero(N));
            p.disturbance_input.d.push_back(Mat::Zero(N, nd));
            Mat dLu = Mat::Zero(N, nu);
            for (int i = 0; i < N; ++i) dLu(i, k) = mode_slope(i + 1, x[k]);
            p.sensor_output.d.push_back(dLu.transpose());
            Mat dCe = Mat::Zero(ne, N);
            dCe.topRows(nu) = dLu.transpose();
            p.error_output.d.push_back(std::move(dCe));
            p.control_input.d.push_back(std::move(dLu));
        }
    }
    return p;
}

Options<BeamSpec> beam_options() {
    Options<BeamSpec> o;
    o.real("length", &BeamSpec::length, "m", "beam length L").above(0.0);
    o.real("EI", &BeamSpec::EI, "N m^2", "flexural rigidity E I").above(0.0);
    o.real("rhoA", &BeamSpec::rhoA, "kg/m", "mass per unit length rho S").above(0.0);
    o.integer("modes", &BeamSpec::modes, "number of assumed modes N").in(1, 200);
    o.real("damping", &BeamSpec::damping, "", "modal damping ratio zeta of every mode").above(0.0).at_most(1.0);
    o.real("edge_margin", &BeamSpec::edge_margin, "L",
           "pairs are kept in [margin L, (1 - margin) L]: at a support a pair has no authority and J jumps")
        .at_least(0.0)
        .below(0.5);
    return o;
}

namespace {
// The one key of each [[actuator]] and [[disturbance]].
struct Point {
    double position = 0.0;
};
Options<Point> position_options(std::string description) {
    Options<Point> o;
    o.real("position", &Point::position, "m", std::move(description)).required();
    return o;
}
}  // namespace

PluginInfo plugin_info() {
    PluginInfo info;
    info.name = "beam_modal";
    info.kind = PluginKind::structure;
    info.version = "1.0";
    info.description = "Simply supported beam by assumed modes (Sec. 6.1, (6.1)-(6.3)) with point pairs and point disturbances";
    info.parameters = beam_options().specs();
    info.pair_parameters = position_options("start position of the pair along the beam").specs();
    info.disturbance_parameters = position_options("position of the point disturbance").specs();
    return info;
}

BeamSpec spec_from_setup(const StructureSetup& setup) {
    const ParameterSet& s = setup.structure;
    BeamSpec spec = beam_options().read(s);
    if (setup.pairs.empty())
        throw ConfigError(s.where("plugin"), "actuator", "no actuator/sensor pair is given",
                          "add at least one [[actuator]] entry with position = <metres>");
    if (setup.disturbances.empty())
        throw ConfigError(s.where("plugin"), "disturbance", "no disturbance is given",
                          "add at least one [[disturbance]] entry with position = <metres>");
    const double margin = spec.edge_margin * spec.length;
    const Options<Point> point = position_options("");
    for (const ParameterSet& pair : setup.pairs) {
        const double x = point.read(pair).position;
        if (x < margin || x > spec.length - margin)
            throw pair.error("position", fmt::format("{} m is outside the beam's admissible range [{}, {}] m", x,
                                                     margin, spec.length - margin),
                             fmt::format("put the pair between {} and {} m", margin, spec.length - margin));
        spec.pairs.push_back(x);
    }
    for (const ParameterSet& d : setup.disturbances) {
        const double x = point.read(d).position;
        if (x <= 0.0 || x >= spec.length)
            throw d.error("position", fmt::format("{} m is not inside the beam (0, {}) m", x, spec.length),
                          fmt::format("put the disturbance strictly between 0 and {} m (at a support it does nothing)",
                                      spec.length));
        spec.disturbances.push_back(x);
    }
    return spec;
}

}  // namespace flexloc::beam_modal
