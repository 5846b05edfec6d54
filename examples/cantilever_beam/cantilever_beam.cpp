#include "cantilever_beam.hpp"

#include <flexloc/errors.hpp>

#include <Eigen/Eigenvalues>
#include <fmt/format.h>

#include <cmath>

namespace cantilever {

using flexloc::Mat;
using flexloc::Vec;

flexloc::Options<Spec> spec_options() {
    flexloc::Options<Spec> o;
    o.real("length", &Spec::length, "m", "beam length L").above(0.0);
    o.real("EI", &Spec::EI, "N m^2", "bending stiffness").above(0.0);
    o.real("rhoA", &Spec::rhoA, "kg/m", "mass per unit length").above(0.0);
    o.real("damping", &Spec::damping, "", "modal damping ratio zeta of every mode").above(0.0);
    o.integer("modes", &Spec::modes, "modes kept").in(1, 12);
    // Monomials xi^2..xi^(basis+1) grow ill-conditioned beyond about 12.
    o.integer("basis", &Spec::basis, "Ritz functions (>= modes)").in(1, 12);
    o.check("basis", [](const Spec& s) { return s.basis >= s.modes; }, "fewer Ritz functions than modes: they cannot give that many modes",
            "set basis >= modes (a few more than modes makes the kept modes accurate)");
    return o;
}

flexloc::Options<Point> point_options() {
    flexloc::Options<Point> o;
    o.real("position", &Point::position, "m", "distance from the clamp, in [0, L]").required().at_least(0.0);
    return o;
}

Spec spec_from_setup(const flexloc::StructureSetup& setup) {
    Spec spec = spec_options().read(setup.structure);
    const flexloc::Options<Point> point = point_options();
    auto position = [&](const flexloc::ParameterSet& entry, const char* what) {
        const double x = point.read(entry).position;
        if (x < 0.0 || x > spec.length)
            throw entry.error("position", fmt::format("{} m is off the beam [0, {}] m", x, spec.length),
                              fmt::format("put the {} on the beam", what));
        return x;
    };
    for (const auto& pair : setup.pairs) spec.pairs.push_back(position(pair, "pair"));
    for (const auto& disturbance : setup.disturbances) spec.disturbances.push_back(position(disturbance, "disturbance"));
    return spec;
}

CantileverBeam::CantileverBeam(Spec spec) : spec_(std::move(spec)) {
    // Ritz functions phi_j(xi) = xi^(j+2), xi = s / L: w = w' = 0 at the clamp (s = 0).
    //   M_ij = rhoA L int_0^1 xi^(i+2) xi^(j+2) dxi          = rhoA L / (i + j + 5)
    //   K_ij = EI / L^3 int_0^1 phi_i'' phi_j'' dxi = EI / L^3 (i+2)(i+1)(j+2)(j+1) / (i + j + 1)
    const int nb = spec_.basis;
    const double L = spec_.length;
    Mat M(nb, nb), K(nb, nb);
    for (int i = 0; i < nb; ++i)
        for (int j = 0; j < nb; ++j) {
            M(i, j) = spec_.rhoA * L / (i + j + 5.0);
            K(i, j) = spec_.EI / (L * L * L) * (i + 2.0) * (i + 1.0) * (j + 2.0) * (j + 1.0) / (i + j + 1.0);
        }
    // K a = omega^2 M a; the eigenvectors come M-normalized (a' M a = 1): mass-normalized modes.
    const Eigen::GeneralizedSelfAdjointEigenSolver<Mat> eig(K, M);
    if (eig.info() != Eigen::Success)
        throw flexloc::NumericalError("ritz_eigenproblem", "cantilever_beam: the Ritz eigenproblem did not converge");
    omega_ = eig.eigenvalues().head(spec_.modes).cwiseSqrt();
    ritz_ = eig.eigenvectors().leftCols(spec_.modes);
}

double CantileverBeam::shape(int r, double s) const {
    const double xi = s / spec_.length;
    double value = 0.0, power = xi * xi;
    for (int j = 0; j < spec_.basis; ++j, power *= xi) value += ritz_(j, r) * power;
    return value;
}

double CantileverBeam::slope(int r, double s) const {
    const double xi = s / spec_.length;
    double value = 0.0, power = xi;
    for (int j = 0; j < spec_.basis; ++j, power *= xi) value += ritz_(j, r) * (j + 2.0) * power;
    return value / spec_.length;
}

std::vector<std::string> CantileverBeam::design_variables() const {
    std::vector<std::string> names;
    for (std::size_t i = 0; i < spec_.pairs.size(); ++i) names.push_back(fmt::format("pair{}.x", i + 1));
    return names;
}

Vec CantileverBeam::initial_design() const {
    return Eigen::Map<const Vec>(spec_.pairs.data(), static_cast<Eigen::Index>(spec_.pairs.size()));
}

flexloc::Bounds CantileverBeam::design_bounds() const {
    const auto n = static_cast<Eigen::Index>(spec_.pairs.size());
    return {Vec::Zero(n), Vec::Constant(n, spec_.length)};
}

flexloc::ModalPlant CantileverBeam::modal_plant(const Vec& x, bool derivatives) const {
    const int N = spec_.modes;
    const auto nu = static_cast<int>(x.size());
    const auto nd = static_cast<int>(spec_.disturbances.size());
    const int ne = nd + 1;  // displacement at each disturbance and at the tip
    flexloc::ModalPlant p;
    p.omega.value = omega_;
    p.zeta = Vec::Constant(N, spec_.damping);
    p.disturbance_input.value.resize(N, nd);
    p.control_input.value.resize(N, nu);
    p.error_output.value.resize(ne, N);
    for (int r = 0; r < N; ++r) {
        // A point force f at s enters mode r with phi_r(s) (2.46); a displacement at s is phi_r(s).
        for (int j = 0; j < nd; ++j) p.disturbance_input.value(r, j) = shape(r, spec_.disturbances[j]);
        for (int j = 0; j < nu; ++j) p.control_input.value(r, j) = shape(r, x[j]);
        for (int j = 0; j < nd; ++j) p.error_output.value(j, r) = shape(r, spec_.disturbances[j]);
        p.error_output.value(nd, r) = shape(r, spec_.length);
    }
    // Collocated rate sensors: a sensor sees the rate of its actuator's point.
    p.sensor_output.value = p.control_input.value.transpose();
    for (int j = 0; j < nu; ++j) p.pair_labels.push_back(fmt::format("pair{}", j + 1));
    for (int j = 0; j < nd; ++j) {
        p.disturbance_labels.push_back(fmt::format("d{}", j + 1));
        p.error_labels.push_back(fmt::format("w(d{})", j + 1));
    }
    p.error_labels.push_back("w(tip)");
    if (derivatives) {
        // Only column k of the control input (and row k of the sensor output) moves with x_k;
        // frequencies, disturbances and errors do not depend on x: zero derivatives, not none.
        for (int k = 0; k < nu; ++k) {
            Mat d_control = Mat::Zero(N, nu);
            for (int r = 0; r < N; ++r) d_control(r, k) = slope(r, x[k]);
            p.omega.d.push_back(Vec::Zero(N));
            p.disturbance_input.d.push_back(Mat::Zero(N, nd));
            p.control_input.d.push_back(d_control);
            p.sensor_output.d.push_back(d_control.transpose());
            p.error_output.d.push_back(Mat::Zero(ne, N));
        }
    }
    return p;
}

}  // namespace cantilever
