// Labels for people: the plant's state names (plant.hpp) and tables of named columns (controller.hpp).
#include "flexloc/controller.hpp"
#include "flexloc/errors.hpp"
#include "flexloc/plant.hpp"

#include <fmt/format.h>

namespace flexloc {

namespace {

const char* origin_name(BlockOrigin o) {
    switch (o) {
        case BlockOrigin::physical: return "mode";
        case BlockOrigin::disturbance_weight: return "W_dist";
        case BlockOrigin::error_weight: return "W_er";
        case BlockOrigin::control_weight: return "W_in";
        case BlockOrigin::noise_weight: return "W_sn";
    }
    return "x";
}

}  // namespace

std::vector<std::string> state_labels(const GeneralizedPlant& plant) {
    std::vector<std::string> labels(static_cast<size_t>(plant.states()));
    for (int i = 0; i < plant.states(); ++i) labels[static_cast<size_t>(i)] = fmt::format("x{}", i + 1);
    for (const ModalBlock& b : plant.blocks) {
        if (b.offset < 0 || b.offset + b.size > plant.states()) continue;
        const std::string base = fmt::format("{}{}", origin_name(b.origin), b.channel + 1);
        if (b.origin == BlockOrigin::physical) {
            labels[static_cast<size_t>(b.offset)] = base + ".q";
            if (b.size == 2) labels[static_cast<size_t>(b.offset + 1)] = base + ".v";
        } else if (b.size == 2) {
            labels[static_cast<size_t>(b.offset)] = base + ".a";
            labels[static_cast<size_t>(b.offset + 1)] = base + ".b";
        } else {
            labels[static_cast<size_t>(b.offset)] = base;
        }
    }
    return labels;
}

Table column_table(std::string title, std::vector<std::string> rows,
                   const std::vector<std::pair<std::string, Vec>>& columns) {
    Table t;
    t.title = std::move(title);
    t.rows = std::move(rows);
    t.values = Mat::Zero(static_cast<Eigen::Index>(t.rows.size()), static_cast<Eigen::Index>(columns.size()));
    for (size_t j = 0; j < columns.size(); ++j) {
        const auto& [label, values] = columns[j];
        if (values.size() != t.values.rows())
            throw Error(fmt::format("table \"{}\": column \"{}\" has {} entries for {} rows", t.title, label,
                                    values.size(), t.values.rows()));
        t.columns.push_back(label);
        t.values.col(static_cast<Eigen::Index>(j)) = values;
    }
    return t;
}

}  // namespace flexloc
