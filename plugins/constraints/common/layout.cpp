#include "layout.hpp"

#include "flexloc/errors.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>

namespace flexloc::constraints {

namespace {

// A number or a list of numbers under the first of `keys` the section holds. The structure
// plugins declare their own keys, so several spellings are accepted.
std::optional<std::vector<double>> numbers(const ParameterSet& p, std::initializer_list<const char*> keys) {
    for (const char* key : keys) {
        auto found = p.values().find(key);
        if (found == p.values().end()) continue;
        const ParameterValue& v = found->second;
        if (const double* d = std::get_if<double>(&v)) return std::vector<double>{*d};
        if (const long long* i = std::get_if<long long>(&v)) return std::vector<double>{static_cast<double>(*i)};
        if (const auto* list = std::get_if<std::vector<double>>(&v)) return *list;
    }
    return std::nullopt;
}

}  // namespace

Options<LayoutOptions> layout_options() {
    Options<LayoutOptions> o;
    o.real_list("structure_size", &LayoutOptions::structure_size, "m",
                "[L] or [Lx, Ly]; empty: taken from the [structure] section");
    o.real_list("patch_size", &LayoutOptions::patch_size, "m",
                "[2a] or [2a, 2b] of every patch; empty: each [[actuator]]'s size");
    o.real_list("patch_elements", &LayoutOptions::patch_elements, "",
                "finite elements across a patch per direction; empty: [[actuator]] 'elements' or 2");
    o.real_list("disturbance_positions", &LayoutOptions::disturbance_positions, "m",
                "disturbance coordinates, dims per point; empty: each [[disturbance]]'s position");
    o.choice("position_reference", &LayoutOptions::centred, {{"corner", false}, {"center", true}},
             "a pair's design coordinates locate its lower-left corner or its centre");
    return o;
}

Options<LayoutFactors> layout_factor_options(std::string x_key, std::string x_text, std::string y_key,
                                             std::string y_text) {
    Options<LayoutFactors> o;
    o.include(&LayoutFactors::layout, layout_options());
    o.real(std::move(x_key), &LayoutFactors::x, "", std::move(x_text)).above(0.0);
    o.real(std::move(y_key), &LayoutFactors::y, "", std::move(y_text)).above(0.0);
    return o;
}

Layout read_layout(const ConstraintSetup& setup, const LayoutOptions& options, bool need_patch_size) {
    const ParameterSet& own = setup.parameters;
    Layout layout;
    layout.n = static_cast<int>(setup.variables.size());

    // Patches from the design-variable names "<label>.x" / "<label>.y", in order of appearance.
    std::vector<std::string> labels;
    std::map<std::string, int> index;
    for (int k = 0; k < layout.n; ++k) {
        const std::string& name = setup.variables[k];
        const auto dot = name.rfind('.');
        std::string label = name, coord = "x";
        if (dot != std::string::npos) {
            label = name.substr(0, dot);
            coord = name.substr(dot + 1);
        }
        if (coord != "x" && coord != "y") coord = "x";
        if (!index.count(label)) {
            index[label] = static_cast<int>(labels.size());
            labels.push_back(label);
            layout.patches.push_back(Patch{});
            layout.patches.back().label = label;
        }
        Patch& patch = layout.patches[index[label]];
        const int dir = coord == "y" ? 1 : 0;
        if (patch.variable[dir] >= 0)
            throw own.error("plugin", fmt::format("design variables '{}' and another both move {}.{}", name, label, coord),
                            "check the structure's design variables");
        patch.variable[dir] = k;
        if (dir == 1) layout.dims = 2;
    }
    for (const Patch& patch : layout.patches)
        if (layout.dims == 2 && (patch.variable[0] < 0 || patch.variable[1] < 0))
            throw own.error("plugin", fmt::format("pair '{}' has no x or no y design variable", patch.label),
                            "plate constraints need both coordinates of every pair as design variables");

    // Structure size.
    std::optional<std::vector<double>> size =
        options.structure_size.empty() ? std::nullopt : std::optional(options.structure_size);
    if (!size) size = numbers(setup.structure.structure, {"size", "dimensions"});
    if (!size) {
        auto lx = numbers(setup.structure.structure, {"length_x", "lx"});
        auto ly = numbers(setup.structure.structure, {"length_y", "ly"});
        if (lx && ly) size = std::vector<double>{lx->front(), ly->front()};
    }
    if (!size) size = numbers(setup.structure.structure, {"length"});
    if (size && static_cast<int>(size->size()) == 1 && layout.dims == 2) size->push_back(size->front());
    if (!size || static_cast<int>(size->size()) < layout.dims)
        throw own.error("structure_size", "the structure's size is unknown",
                        layout.dims == 2 ? "give structure_size = [Lx, Ly] in this [[constraints]] entry"
                                         : "give structure_size = [L] in this [[constraints]] entry");
    for (int d = 0; d < layout.dims; ++d) {
        layout.length[d] = (*size)[d];
        if (!(layout.length[d] > 0))
            throw own.error("structure_size", fmt::format("length {} must be > 0", layout.length[d]), "");
    }

    // Patch size, element counts, reference point.
    const bool centred = options.centred;
    const std::vector<double>& common_size = options.patch_size;
    const std::vector<double>& common_elements = options.patch_elements;
    for (std::size_t p = 0; p < layout.patches.size(); ++p) {
        Patch& patch = layout.patches[p];
        std::optional<std::vector<double>> sz;
        std::optional<std::vector<double>> el;
        if (!common_size.empty()) sz = common_size;
        if (!common_elements.empty()) el = common_elements;
        if (p < setup.structure.pairs.size()) {
            const ParameterSet& pair = setup.structure.pairs[p];
            // A point pair (beam_fe/plate_fe `type = "point"`) has no extent, whatever its
            // (defaulted) patch keys say.
            const auto type = pair.values().find("type");
            const bool point = type != pair.values().end() && std::holds_alternative<std::string>(type->second) &&
                               std::get<std::string>(type->second) == "point";
            if (!sz && point) sz = std::vector<double>{0.0, 0.0};
            if (!sz) sz = numbers(pair, {"size", "dimensions"});
            if (!sz) {  // beam_fe: patch_length; plate_fe: patch_length_x, patch_length_y
                auto len = numbers(pair, {"length", "patch_length", "patch_length_x"});
                auto wid = numbers(pair, {"width", "patch_length_y"});
                if (len) sz = std::vector<double>{len->front(), wid ? wid->front() : len->front()};
            }
            if (!el) el = numbers(pair, {"elements"});
            if (!el) {  // beam_fe: patch_elements; plate_fe: patch_elements_x, patch_elements_y
                auto ex = numbers(pair, {"patch_elements", "patch_elements_x"});
                auto ey = numbers(pair, {"patch_elements_y"});
                if (ex) el = std::vector<double>{ex->front(), ey ? ey->front() : ex->front()};
            }
        }
        if (sz && static_cast<int>(sz->size()) == 1 && layout.dims == 2) sz->push_back(sz->front());
        if (need_patch_size && (!sz || static_cast<int>(sz->size()) < layout.dims))
            throw own.error("patch_size", fmt::format("the size of patch '{}' is unknown", patch.label),
                            "give patch_size = [2a, 2b] (plate) or [2a] (beam) in this [[constraints]] entry");
        for (int d = 0; d < layout.dims; ++d) {
            patch.size[d] = sz && static_cast<int>(sz->size()) > d ? (*sz)[d] : 0.0;
            if (need_patch_size && !(patch.size[d] > 0))
                throw own.error("patch_size", fmt::format("patch '{}' has size {} <= 0", patch.label, patch.size[d]),
                                "PZT patches need a positive size");
            patch.offset[d] = centred ? patch.size[d] / 2 : 0.0;
            if (el && !el->empty()) patch.elements[d] = std::max(1, static_cast<int>(std::lround((*el)[std::min<std::size_t>(d, el->size() - 1)])));
        }
    }

    // Disturbances.
    const std::vector<double>& given = options.disturbance_positions;
    if (!given.empty()) {
        if (given.size() % layout.dims != 0)
            throw own.error("disturbance_positions",
                            fmt::format("{} numbers do not make points of {} coordinates", given.size(), layout.dims),
                            "list x (beam) or x, y (plate) of each disturbance");
        for (std::size_t i = 0; i < given.size() / layout.dims; ++i) {
            Point pt;
            pt.label = fmt::format("d{}", i + 1);
            for (int d = 0; d < layout.dims; ++d) pt.position[d] = given[i * layout.dims + d];
            layout.disturbances.push_back(pt);
        }
    } else {
        for (std::size_t i = 0; i < setup.structure.disturbances.size(); ++i) {
            const ParameterSet& dist = setup.structure.disturbances[i];
            Point pt;
            pt.label = fmt::format("d{}", i + 1);
            auto pos = numbers(dist, {"position", "location"});
            if (!pos) {
                auto x = numbers(dist, {"x"});
                auto y = numbers(dist, {"y"});
                if (x) pos = std::vector<double>{x->front(), y ? y->front() : 0.0};
            }
            if (!pos || static_cast<int>(pos->size()) < layout.dims)
                throw own.error("disturbance_positions",
                                fmt::format("the position of disturbance {} is unknown", i + 1),
                                "give disturbance_positions in this [[constraints]] entry");
            for (int d = 0; d < layout.dims; ++d) pt.position[d] = (*pos)[d];
            layout.disturbances.push_back(pt);
        }
    }
    return layout;
}

std::vector<int> element_counts(const Layout& layout, const Vec& x) {
    std::vector<int> counts;
    for (int d = 0; d < layout.dims; ++d) {
        // Every coordinate the remesher pins in this direction, tagged with its owner.
        std::vector<std::pair<double, int>> lines;  // (coordinate, owner patch or -1)
        for (std::size_t p = 0; p < layout.patches.size(); ++p) {
            const Patch& patch = layout.patches[p];
            const double c = layout.corner(x, static_cast<int>(p), d);
            for (int e = 0; e <= patch.elements[d]; ++e)
                lines.push_back({c + patch.size[d] * e / patch.elements[d], static_cast<int>(p)});
        }
        for (const Point& pt : layout.disturbances) lines.push_back({pt.position[d], -1});
        const double tol = 1e-9 * layout.length[d];
        for (std::size_t p = 0; p < layout.patches.size(); ++p) {
            const Patch& patch = layout.patches[p];
            const double c = layout.corner(x, static_cast<int>(p), d);
            std::vector<double> cuts;
            for (const auto& [coordinate, owner] : lines) {
                if (owner == static_cast<int>(p)) continue;
                if (coordinate <= c + tol || coordinate >= c + patch.size[d] - tol) continue;
                bool on_own_node = false;
                for (int e = 1; e < patch.elements[d]; ++e)
                    on_own_node |= std::abs(coordinate - (c + patch.size[d] * e / patch.elements[d])) <= tol;
                bool repeated = false;
                for (double cut : cuts) repeated |= std::abs(cut - coordinate) <= tol;
                if (!on_own_node && !repeated) cuts.push_back(coordinate);
            }
            counts.push_back(patch.elements[d] + static_cast<int>(cuts.size()));
        }
    }
    return counts;
}

std::vector<double> aligned_steps(const Layout& layout, const Vec& x, const Vec& s, double t_max) {
    std::vector<double> steps;
    for (int d = 0; d < layout.dims; ++d) {
        struct Line {
            double at, speed;
            int owner;
        };
        std::vector<Line> lines;  // every mesh line of this direction with its speed along s
        for (std::size_t p = 0; p < layout.patches.size(); ++p) {
            const Patch& patch = layout.patches[p];
            const double c = layout.corner(x, static_cast<int>(p), d);
            for (int e = 0; e <= patch.elements[d]; ++e)
                lines.push_back({c + patch.size[d] * e / patch.elements[d], s[patch.variable[d]], static_cast<int>(p)});
        }
        for (const Point& pt : layout.disturbances) lines.push_back({pt.position[d], 0.0, -1});
        for (const Line& node : lines) {
            if (node.owner < 0) continue;
            for (const Line& other : lines) {
                if (other.owner == node.owner || other.speed == node.speed) continue;
                const double t = (other.at - node.at) / (node.speed - other.speed);
                if (t > 0 && t < t_max) steps.push_back(t);
            }
        }
    }
    std::sort(steps.begin(), steps.end());
    steps.erase(std::unique(steps.begin(), steps.end()), steps.end());
    return steps;
}

}  // namespace flexloc::constraints
