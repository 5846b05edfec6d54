#include "fe_common/mesh1d.hpp"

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

Mesh1D build_mesh_1d(double length, double max_element_length, const std::vector<Pin>& pins, int design_size,
                     double merge_tolerance) {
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
    mesh.pin_node.assign(pins.size(), -1);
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
        for (int p : a.pins) mesh.pin_node[p] = a_index;
        if (a.conflict) {
            std::string names;
            for (const auto& l : a.labels) names += (names.empty() ? "" : ", ") + l;
            mesh.conflicts.push_back(names);
        }
        if (s + 1 == keys.size()) break;
        const KeyNode& b = keys[s + 1];
        const double span = b.coordinate - a.coordinate;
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
    return mesh;
}

}  // namespace flexloc::fe
