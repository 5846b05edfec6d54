// One-dimensional remeshing (thesis Sec. 5.2, 5.4): a line [0, L] is cut at every "pin" (a pair,
// a patch node or a disturbance coordinate) and every span between neighbouring pins is divided
// uniformly into the fewest elements no longer than the maximum element length (+1 %, see .cpp). A pin's node thus
// always sits exactly at its coordinate, and every node coordinate is an affine function of the
// pinned coordinates, which gives the element-length derivatives (5.1)-(5.2) exactly.
#pragma once

#include "flexloc/types.hpp"

#include <string>
#include <vector>

namespace flexloc::fe {

/// A coordinate the mesh must have a node at.
struct Pin {
    double coordinate = 0.0;
    int design_variable = -1;  ///< index of the design variable that moves it (d coordinate/d x_k = 1), -1: fixed
    std::string label;         ///< for messages, e.g. "pair1"
    /// A point pair may go without a node of its own: when it comes closer than the minimum gap
    /// to another node, it is placed inside an element instead (its load by the element's shape
    /// functions), so that the optimizer can bring it next to a disturbance or another pair
    /// without creating an arbitrarily short, ill-conditioned element.
    bool embeddable = false;
};

struct Mesh1D {
    Vec nodes;                   ///< node coordinates, ascending, nodes[0] = 0, nodes[end] = L
    Mat node_derivative;         ///< n_nodes x n_design: d nodes(i) / d x_k
    std::vector<int> pin_node;   ///< node index of each pin (-1: embedded in an element)
    std::vector<int> pin_element;        ///< embedded pins: the element holding it (else -1)
    std::vector<double> pin_xi;          ///< embedded pins: (x - x_left) / l in [0, 1]
    Mat pin_xi_derivative;               ///< n_pins x n_design: d xi / d x_k of embedded pins
    /// Pins closer than the merge tolerance that move differently (or one moves, one is fixed) share
    /// a node: the model is right, but its derivative is not defined there.
    std::vector<std::string> conflicts;
    /// Key nodes that move differently and are closer than kMinElementFraction of the maximum
    /// element length but not merged: the element between them is degenerate and the model's
    /// values are wrong (measured on plate_2pzt_6_5: J off by 2 % at a 1e-5 m gap, by 99.8 % at
    /// 2.4e-7 m), so the structure refuses such a mesh whether or not derivatives are asked.
    std::vector<std::string> degenerate;

    int elements() const { return static_cast<int>(nodes.size()) - 1; }
    double element_length(int e) const { return nodes(e + 1) - nodes(e); }
    /// d (length of element e) / d x_k
    double element_length_derivative(int e, int k) const {
        return node_derivative(e + 1, k) - node_derivative(e, k);
    }
};

/// Shortest span between key nodes (pins, ends) that move differently, as a fraction of the
/// maximum element length; closer ones are reported in Mesh1D::degenerate.
inline constexpr double kMinElementFraction = 1e-3;

/// Builds the mesh. Pins within `merge_tolerance` of each other (or of an end) share one node.
/// Pins must lie in [0, length]; the caller checks that and reports it as a ConfigError.
/// Embeddable pins closer than `min_gap` to a node they do not move with are embedded.
Mesh1D build_mesh_1d(double length, double max_element_length, const std::vector<Pin>& pins, int design_size,
                     double merge_tolerance, double min_gap = 0.0);

}  // namespace flexloc::fe
