// SPDX-License-Identifier: MIT
#include "gmf/geometry/voxel.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "estimators/test_scene.hpp"
#include "gmf/core/error.hpp"

namespace gmf::geometry {
namespace {

TEST(VoxelDownSample, CentroidsColoursNormalsAndOrder) {
    // Grid origin = min corner - half a voxel = (-0.5, -0.5, -0.5) for voxel 1: cells are
    // [-0.5, 0.5), [0.5, 1.5), ...
    PointCloud c;
    c.points = {
        {2.0, 0.0, 0.0}, {0.0, 0.0, 0.0}, {0.2, 0.2, 0.0}, {2.2, 0.0, 0.0}, {0.0, 1.0, 0.0}};
    c.colors = {{1, 0, 0}, {0, 0, 1}, {0, 1, 1}, {0, 0, 0}, {1, 1, 1}};
    c.normals = {{0, 0, 1}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {0, 0, -1}};
    const PointCloud v = voxel_down_sample(c, 1.0);
    ASSERT_EQ(v.size(), 3u);
    ASSERT_EQ(v.colors.size(), 3u);
    ASSERT_EQ(v.normals.size(), 3u);
    // Voxel order: x index, then y, then z: (0,0,0), (0,1,0), (2,0,0).
    EXPECT_TRUE(v.points[0].isApprox(Eigen::Vector3d(0.1, 0.1, 0.0)));
    EXPECT_TRUE(v.points[1].isApprox(Eigen::Vector3d(0.0, 1.0, 0.0)));
    EXPECT_TRUE(v.points[2].isApprox(Eigen::Vector3d(2.1, 0.0, 0.0)));
    EXPECT_TRUE(v.colors[0].isApprox(Eigen::Vector3d(0.0, 0.5, 1.0)));
    EXPECT_TRUE(v.colors[2].isApprox(Eigen::Vector3d(0.5, 0.0, 0.0)));
    EXPECT_TRUE(v.normals[0].isApprox(Eigen::Vector3d(1, 1, 0).normalized()));
    EXPECT_TRUE(v.normals[1].isApprox(Eigen::Vector3d(0, 0, -1)));
    for (const auto& n : v.normals) EXPECT_NEAR(n.norm(), 1.0, 1e-12);
}

TEST(VoxelDownSample, CountOnARegularGridAndDeterminism) {
    // 10 points per axis at 1 cm spacing, voxel 2.5 cm: grid coordinate 0.4 k + 0.5, so the cells
    // per axis are 0,0,1,1,2,2,2,3,3,4 (no point near a cell boundary): 5 x 5 x 5 voxels.
    PointCloud c;
    for (int x = 0; x < 10; ++x)
        for (int y = 0; y < 10; ++y)
            for (int z = 0; z < 10; ++z) c.points.push_back({0.01 * x, 0.01 * y, 0.01 * z});
    const PointCloud v = voxel_down_sample(c, 0.025);
    EXPECT_EQ(v.size(), 125u);
    // The first voxel holds k = 0, 1 on every axis: centroid (0.005, 0.005, 0.005).
    EXPECT_TRUE(v.points[0].isApprox(Eigen::Vector3d(0.005, 0.005, 0.005), 1e-12));
    // A shuffled input gives the same output in the same order.
    PointCloud shuffled = c;
    Rng rng(7);
    for (std::size_t i = shuffled.size() - 1; i > 0; --i) {
        std::swap(shuffled.points[i], shuffled.points[rng.index(i + 1)]);
    }
    const PointCloud v2 = voxel_down_sample(shuffled, 0.025);
    ASSERT_EQ(v2.size(), v.size());
    for (std::size_t i = 0; i < v.size(); ++i)
        EXPECT_TRUE(v.points[i].isApprox(v2.points[i], 1e-12));
}

TEST(VoxelDownSample, SceneReduction) {
    const PointCloud scene = test::make_scene(11, 50000);
    const PointCloud v = voxel_down_sample(scene, 0.05);
    // Every output point is a centroid, so no two share a 5 cm voxel.
    EXPECT_GT(v.size(), 3000u);
    EXPECT_LT(v.size(), 12000u);
    EXPECT_EQ(v.colors.size(), v.size());
    EXPECT_TRUE(v.normals.empty());
}

TEST(VoxelDownSample, BadInput) {
    PointCloud c;
    EXPECT_TRUE(voxel_down_sample(c, 0.05).empty());
    c.points = {{0, 0, 0}, {std::nan(""), 0, 0}};
    EXPECT_THROW(voxel_down_sample(c, 0.05), InvalidArgument);
    c.points = {{0, 0, 0}};
    EXPECT_THROW(voxel_down_sample(c, 0.0), InvalidArgument);
    EXPECT_THROW(voxel_down_sample(c, -1.0), InvalidArgument);
    EXPECT_THROW(voxel_down_sample(c, std::nan("")), InvalidArgument);
    c.points = {{0, 0, 0}, {1e6, 0, 0}};
    EXPECT_THROW(voxel_down_sample(c, 1e-12), InvalidArgument);
    // Wide grids take the unpacked path and still work.
    const PointCloud wide = voxel_down_sample(c, 1e-3);
    EXPECT_EQ(wide.size(), 2u);
}

}  // namespace
}  // namespace gmf::geometry
