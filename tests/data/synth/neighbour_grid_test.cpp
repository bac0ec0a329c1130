// SPDX-License-Identifier: MIT
#include "gmf/data/synth/neighbour_grid.hpp"

#include <gtest/gtest.h>

#include <vector>

#include "gmf/core/error.hpp"
#include "gmf/core/rng.hpp"

using gmf::data::synth::NeighbourGrid;

TEST(NeighbourGrid, AgreesWithBruteForceIncludingNearTheRadius) {
    gmf::Rng rng(3);
    std::vector<Eigen::Vector3d> pts;
    for (int k = 0; k < 2000; ++k) {
        pts.emplace_back(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-0.2, 0.2));
    }
    const double r = 0.03;
    const NeighbourGrid grid(pts, r);
    EXPECT_EQ(grid.size(), pts.size());
    int hits = 0, misses = 0;
    for (int k = 0; k < 5000; ++k) {
        Eigen::Vector3d q;
        if (k % 2 == 0) {
            // Just inside or just outside the radius of a point: the boundary cases.
            const Eigen::Vector3d dir =
                Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal()).normalized();
            q = pts[rng.index(pts.size())] + dir * r * rng.uniform(0.98, 1.02);
        } else {
            q = Eigen::Vector3d(rng.uniform(-1.2, 1.2), rng.uniform(-1.2, 1.2),
                                rng.uniform(-0.4, 0.4));
        }
        bool brute = false;
        for (const auto& p : pts) brute = brute || (p - q).squaredNorm() <= r * r;
        ASSERT_EQ(grid.has_neighbour(q), brute) << "query " << q.transpose();
        (brute ? hits : misses) += 1;
    }
    EXPECT_GT(hits, 1000);  // both answers were exercised
    EXPECT_GT(misses, 1000);
}

TEST(NeighbourGrid, NegativeCoordinatesEmptyCloudAndBadRadius) {
    const NeighbourGrid grid({{-5.001, -0.001, -7.0}}, 0.01);
    EXPECT_TRUE(grid.has_neighbour({-5.0, 0.0, -7.0}));
    EXPECT_FALSE(grid.has_neighbour({-5.0, 0.02, -7.0}));
    const NeighbourGrid empty({}, 0.01);
    EXPECT_FALSE(empty.has_neighbour({0, 0, 0}));
    EXPECT_THROW(NeighbourGrid({}, 0.0), gmf::InvalidArgument);
    EXPECT_THROW(NeighbourGrid({}, -1.0), gmf::InvalidArgument);
}
