#include "fe_common/mesh1d.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numeric>

namespace flexloc::fe {

namespace {
struct KeyNode {
    double coordinate;
    int design_variable;  // -1: fixed
    std::vector<int> pins;
    std::vector<std::string> labels;
    bool conflict = false;
};
}  // namespace

Mesh1D build_mesh_1d(double length, double max_element_length, const std::vector<Pin>& all_pins, int design_size,
                     double merge_tolerance, double min_gap) {
    // Which embeddable pins get no node: those within min_gap of a node they do not move with
    // (the ends, fixed pins, and pins accepted before them).
    std::vector<bool> embedded(all_pins.size(), false);
    {
        std::vector<std::pair<double, int>> accepted = {{0.0, -1}, {length, -1}};
        for (const Pin& p : all_pins)
            if (!p.embeddable) accepted.push_back({p.coordinate, p.design_variable});
        for (std::size_t i = 0; i < all_pins.size(); ++i) {
            const Pin& p = all_pins[i];
            if (!p.embeddable || min_gap <= 0.0) continue;
            bool close = false;
            for (const auto& [c, v] : accepted)
                if (v != p.design_variable && std::abs(c - p.coordinate) < min_gap) close = true;
            if (close) embedded[i] = true;
            else accepted.push_back({p.coordinate, p.design_variable});
        }
    }
    std::vector<Pin> pins;
    std::vector<int> original;  // index into all_pins
    for (std::size_t i = 0; i < all_pins.size(); ++i)
        if (!embedded[i]) {
            pins.push_back(all_pins[i]);
            original.push_back(static_cast<int>(i));
        }

    // Key nodes: both ends (fixed) and every pin, sorted; close ones merged.
    std::vector<int> order(pins.size());
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(),
                     [&](int a, int b) { return pins[a].coordinate < pins[b].coordinate; });

    std::vector<KeyNode> keys;
    keys.push_back({0.0, -1, {}, {"end x=0"}});
    for (int p : order) {
        const Pin& pin = pins[p];
        KeyNode& last = keys.back();
        if (std::abs(pin.coordinate - last.coordinate) <= merge_tolerance) {
            if (pin.design_variable != last.design_variable) last.conflict = true;
            last.pins.push_back(p);
            last.labels.push_back(pin.label);
        } else {
            keys.push_back({pin.coordinate, pin.design_variable, {p}, {pin.label}});
        }
    }
    if (std::abs(length - keys.back().coordinate) <= merge_tolerance) {
        if (keys.back().design_variable != -1) keys.back().conflict = true;
        keys.back().coordinate = length;
        keys.back().design_variable = -1;
        keys.back().labels.push_back("end");
    } else {
        keys.push_back({length, -1, {}, {"end"}});
    }
    keys.front().coordinate = 0.0;

    // Each span is divided uniformly; interior nodes interpolate the span ends' derivatives.
    std::vector<double> coordinates;
    std::vector<Vec> derivatives;
    Mesh1D mesh;
    std::vector<int> node_of(pins.size(), -1);
    auto unit = [&](int k) {
        Vec d = Vec::Zero(design_size);
        if (k >= 0) d(k) = 1.0;
        return d;
    };
    for (std::size_t s = 0; s < keys.size(); ++s) {
        const KeyNode& a = keys[s];
        const int a_index = static_cast<int>(coordinates.size());
        coordinates.push_back(a.coordinate);
        derivatives.push_back(unit(a.design_variable));
        for (int p : a.pins) node_of[p] = a_index;
        if (a.conflict) {
            std::string names;
            for (const auto& l : a.labels) names += (names.empty() ? "" : ", ") + l;
            mesh.conflicts.push_back(names);
        }
        if (s + 1 == keys.size()) break;
        const KeyNode& b = keys[s + 1];
        const double span = b.coordinate - a.coordinate;
        if (span < kMinElementFraction * max_element_length && a.design_variable != b.design_variable)
            mesh.degenerate.push_back(fmt::format("{} and {} are {:.3g} m apart", fmt::join(a.labels, ", "),
                                                  fmt::join(b.labels, ", "), span));
        // Up to 1 % over the maximum length is tolerated, so that round positions (a span of exactly
        // 3 h_max, as 0.35..0.65 with 10 elements) do not sit on a change of the element count,
        // where the model jumps by the mesh error and finite differences would straddle two meshes.
        const int count = std::max(1, static_cast<int>(std::ceil(span / max_element_length - 0.01)));
        const Vec da = unit(a.design_variable), db = unit(b.design_variable);
        for (int j = 1; j < count; ++j) {
            const double t = static_cast<double>(j) / count;
            coordinates.push_back(a.coordinate + t * span);
            derivatives.push_back((1.0 - t) * da + t * db);
        }
    }
    mesh.nodes = Eigen::Map<Vec>(coordinates.data(), static_cast<Eigen::Index>(coordinates.size()));
    mesh.node_derivative.resize(static_cast<Eigen::Index>(coordinates.size()), design_size);
    for (std::size_t i = 0; i < derivatives.size(); ++i)
        mesh.node_derivative.row(static_cast<Eigen::Index>(i)) = derivatives[i].transpose();

    const auto n_all = static_cast<Eigen::Index>(all_pins.size());
    mesh.pin_node.assign(all_pins.size(), -1);
    mesh.pin_element.assign(all_pins.size(), -1);
    mesh.pin_xi.assign(all_pins.size(), 0.0);
    mesh.pin_xi_derivative = Mat::Zero(n_all, design_size);
    for (std::size_t j = 0; j < pins.size(); ++j) mesh.pin_node[original[j]] = node_of[j];
    for (std::size_t i = 0; i < all_pins.size(); ++i) {
        if (!embedded[i]) continue;
        const Pin& p = all_pins[i];
        int e = 0;
        while (e + 1 < mesh.elements() && mesh.nodes(e + 1) < p.coordinate) ++e;
        const double l = mesh.element_length(e), xi = std::clamp((p.coordinate - mesh.nodes(e)) / l, 0.0, 1.0);
        mesh.pin_element[i] = e;
        mesh.pin_xi[i] = xi;
        // xi = (c - x_e) / l_e: d xi = (dc - dx_e - xi dl_e) / l_e
        for (int k = 0; k < design_size; ++k) {
            const double dc = (k == p.design_variable) ? 1.0 : 0.0;
            mesh.pin_xi_derivative(static_cast<Eigen::Index>(i), k) =
                (dc - mesh.node_derivative(e, k) - xi * mesh.element_length_derivative(e, k)) / l;
        }
    }
    return mesh;
}

}  // namespace flexloc::fe
