// The geometry the constraints of Sec. 3.4 need: structure size, PZT patches (which design
// variables move them, their size and element counts) and disturbance points.
#pragma once

#include "flexloc/plugin.hpp"

#include <string>
#include <vector>

namespace flexloc::constraints {

struct Patch {
    std::string label;       ///< e.g. "pair1"
    int variable[2] = {-1, -1};  ///< design-variable index of the x (and y) coordinate
    double size[2] = {0, 0};     ///< 2a, 2b
    double offset[2] = {0, 0};   ///< corner = variable - offset (size/2 when positions are centres)
    int elements[2] = {2, 2};    ///< finite elements across the patch per direction (Fig. 6.38)
};

struct Point {
    std::string label;
    double position[2] = {0, 0};
};

struct Layout {
    int dims = 1;                    ///< 1: beam (x only), 2: plate (x, y)
    int n = 0;                       ///< design vector size
    double length[2] = {0, 0};       ///< structure length in x (and y)
    std::vector<Patch> patches;
    std::vector<Point> disturbances;

    /// Lower-left corner coordinate of patch p in direction dir (0: x, 1: y) at x.
    double corner(const Vec& x, int p, int dir) const {
        const Patch& patch = patches[p];
        return x[patch.variable[dir]] - patch.offset[dir];
    }
    static const char* axis(int dir) { return dir == 0 ? "x" : "y"; }
};

/// The keys every layout-based constraint plugin accepts (overrides of what the structure says);
/// an empty list means "from the structure's sections".
struct LayoutOptions {
    std::vector<double> structure_size, patch_size, patch_elements, disturbance_positions;
    bool centred = false;  ///< position_reference = "center" (default "corner")
};
Options<LayoutOptions> layout_options();

/// The layout keys and two positive factors, in x and y (the patch size over them is a distance).
struct LayoutFactors {
    LayoutOptions layout;
    double x = 3.0;
    double y = 3.0;
};
Options<LayoutFactors> layout_factor_options(std::string x_key, std::string x_text, std::string y_key,
                                             std::string y_text);

/// Reads the layout from the setup. The constraint entry's own keys (`options`, read from
/// setup.parameters) take precedence over the structure's sections. Throws ConfigError naming
/// what is missing.
Layout read_layout(const ConstraintSetup& setup, const LayoutOptions& options, bool need_patch_size);

/// Element counts of every patch in each direction at x: the patch's own elements plus one per
/// distinct foreign mesh line (another patch's edge or node, a disturbance coordinate) that cuts
/// it strictly inside and not on one of its own nodes (the remesher pins every such coordinate).
std::vector<int> element_counts(const Layout& layout, const Vec& x);

/// Steps t in (0, t_max) at which, along x + t s, a foreign mesh line meets a node (edge or inner
/// node) of a patch: the configurations of Fig. 3.7 (t0, t1, t2 of Sec. 3.5 step 6). Ascending.
std::vector<double> aligned_steps(const Layout& layout, const Vec& x, const Vec& s, double t_max);

}  // namespace flexloc::constraints
