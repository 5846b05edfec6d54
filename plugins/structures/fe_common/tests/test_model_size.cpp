// The FE memory estimate that beam_fe and plate_fe check before building a model.
#include "fe_common/mesh1d.hpp"
#include "fe_common/model_size.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <random>

using namespace flexloc;
using namespace flexloc::fe;

TEST(FeModelSize, ElementBoundHoldsForRandomPins) {
    // The estimate must bound the mesh that build_mesh_1d really makes, or a model could slip past.
    std::mt19937 rng(14);
    std::uniform_real_distribution<double> where(0.0, 1.0);
    for (int trial = 0; trial < 200; ++trial) {
        const int base = 1 + trial % 37, count = trial % 11;
        std::vector<Pin> pins;
        // fmt::format, not "p" + std::to_string(k): GCC 12 warns falsely on the latter (-Wrestrict, bug 105329).
        for (int k = 0; k < count; ++k) pins.push_back({where(rng), k % 2 ? -1 : 0, fmt::format("p{}", k)});
        const Mesh1D mesh = build_mesh_1d(1.0, 1.0 / base, pins, 1, 1e-9);
        EXPECT_LE(mesh.elements(), mesh_elements_bound(base, count)) << "trial " << trial;
    }
}

TEST(FeModelSize, GrowsWithTheMeshAndThePairs) {
    FeModelSize small;
    small.elements = 36;
    small.dofs = 147;
    small.element_dofs = 12;
    small.row_entries = 27;
    small.factor_bandwidth = 40;
    small.moving_elements = 12;
    small.pairs = 1;
    small.design_size = 2;
    small.observations = 3;
    small.modes = 10;
    EXPECT_LT(small.bytes(), 5e6);  // the thesis plate: a few MB

    FeModelSize huge = small;  // elements_x = 1e9 on an 8-element width
    huge.elements = 8e9;
    huge.dofs = 2.7e10;
    EXPECT_GT(huge.mesh_bytes(), 1e12);
    FeModelSize dense = small;
    dense.dense = true;
    dense.dofs = 1e5;
    EXPECT_GT(dense.mesh_bytes(), 8.0 * 1e5 * 1e5);  // a dense 1e5 x 1e5 matrix alone is 80 GB

    FeModelSize pairs = small;  // 2000 pairs: 4000 design variables, dense coupling per pair
    pairs.pairs = 2000;
    pairs.design_size = 4000;
    pairs.observations = 4001;
    pairs.dofs = 1.2e7;
    EXPECT_GT(pairs.pair_bytes(), pairs.mesh_bytes());
    EXPECT_NE(pairs.describe().find("4000 design variables"), std::string::npos) << pairs.describe();
}
