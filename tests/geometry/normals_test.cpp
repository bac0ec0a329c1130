// SPDX-License-Identifier: MIT
#include "gmf/geometry/normals.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "estimators/test_scene.hpp"
#include "gmf/core/error.hpp"
#include "gmf/geometry/voxel.hpp"
#include "gmf/io/ply.hpp"
#include "test_data.hpp"

namespace gmf::geometry {
namespace {

TEST(EstimateNormals, TiltedPlaneUnitAndOriented) {
    // z = 0.5 x - 0.2 y + 1 on a 1 cm grid; true normal +-(-0.5, 0.2, 1)/|.|.
    PointCloud c;
    for (int i = 0; i < 40; ++i)
        for (int j = 0; j < 40; ++j) {
            const double x = 0.01 * i, y = 0.01 * j;
            c.points.push_back({x, y, 0.5 * x - 0.2 * y + 1.0});
        }
    const Eigen::Vector3d truth = Eigen::Vector3d(-0.5, 0.2, 1.0).normalized();
    NormalOptions o;
    o.radius = 0.05;
    estimate_normals(c, o);
    ASSERT_EQ(c.normals.size(), c.size());
    for (std::size_t i = 0; i < c.size(); ++i) {
        const Eigen::Vector3d& n = c.normals[i];
        EXPECT_NEAR(n.norm(), 1.0, 1e-12);
        // The origin is below the plane (z = 1 at the origin's x, y), so normals point down.
        EXPECT_NEAR(n.dot(-truth), 1.0, 1e-9) << i;
        EXPECT_GT(n.dot(-c.points[i]), 0.0);
    }
    // Another viewpoint above the plane flips them all.
    o.orient_towards = {0.2, 0.2, 5.0};
    estimate_normals(c, o);
    for (const auto& n : c.normals) EXPECT_NEAR(n.dot(truth), 1.0, 1e-9);
}

TEST(EstimateNormals, SphereNormalsAreRadial) {
    Rng rng(3);
    PointCloud c;
    for (int i = 0; i < 4000; ++i) c.points.push_back(0.5 * test::random_unit(rng));
    NormalOptions o;
    o.radius = 0.1;
    o.orient_towards = {0, 0, 0};  // the centre: every normal points inwards
    estimate_normals(c, o);
    double worst = 1.0;
    for (std::size_t i = 0; i < c.size(); ++i) {
        worst = std::min(worst, c.normals[i].dot(-c.points[i].normalized()));
    }
    EXPECT_GT(worst, 0.99);
}

TEST(EstimateNormals, ReplacesExistingNormalsAndHandlesEmpty) {
    PointCloud c = test::make_scene(5, 3000);
    c.normals.assign(c.size(), Eigen::Vector3d(1, 0, 0));
    estimate_normals(c);
    std::size_t floor_up = 0, floor = 0;
    for (std::size_t i = 0; i < c.size(); ++i) {
        EXPECT_NEAR(c.normals[i].norm(), 1.0, 1e-12);
        if (std::abs(c.points[i].z()) < 1e-12 && c.points[i].x() > 1.5 && c.points[i].y() < 2.0 &&
            c.points[i].y() > 1.6) {
            ++floor;
            // The default viewpoint, the origin, lies in the floor's plane: check the axis only.
            floor_up += std::abs(c.normals[i].z()) > 0.999;
        }
    }
    ASSERT_GT(floor, 20u);
    EXPECT_EQ(floor_up, floor);
    PointCloud empty;
    estimate_normals(empty);
    EXPECT_TRUE(empty.normals.empty());
}

TEST(EstimateNormals, BadInput) {
    PointCloud c;
    c.points = {{0, 0, 0}, {1, 0, 0}, {0, std::nan(""), 0}};
    EXPECT_THROW(estimate_normals(c), InvalidArgument);
    c.points = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
    NormalOptions o;
    o.radius = 0.0;
    EXPECT_THROW(estimate_normals(c, o), InvalidArgument);
    o = {};
    o.max_nn = 2;
    EXPECT_THROW(estimate_normals(c, o), InvalidArgument);
    o = {};
    o.orient_towards.x() = std::nan("");
    EXPECT_THROW(estimate_normals(c, o), InvalidArgument);
}

TEST(EstimateNormals, FewNeighboursGetTheFallback) {
    // An isolated point and a pair: fewer than 3 points span no plane.
    PointCloud c;
    c.points = {{0, 0, 5}, {3, 0, 5}, {3.01, 0, 5}};
    NormalOptions o;
    o.orient_towards = {0, 0, 10};
    estimate_normals(c, o);
    for (const auto& n : c.normals) EXPECT_EQ(n, Eigen::Vector3d(0, 0, 1));
    o.orient_towards = {0, 0, 0};  // below: the fallback is flipped like any normal
    estimate_normals(c, o);
    for (const auto& n : c.normals) EXPECT_EQ(n, Eigen::Vector3d(0, 0, -1));
}

TEST(EstimateNormals, MatchesOpen3dOnARealFragmentForAnyThreadCount) {
    const auto path = test::real_data(
        "3dmatch_fragments_redkitchen/geotransformer_demo_pair_0_6/cloud_bin_0.ply");
    GMF_REQUIRE_DATA(path);
    const PointCloud cloud = voxel_down_sample(io::read_ply(path), 0.05);
    ASSERT_GT(cloud.size(), 4000u);
    PointCloud ours = cloud, ref = cloud;
    estimate_normals(ours);
    detail::estimate_normals_open3d(ref);
    // Same neighbourhoods, same orientation; the two eigen-solvers agree to ~2e-8 rad.
    double worst = 0.0;
    for (std::size_t i = 0; i < cloud.size(); ++i) {
        const double dot = ours.normals[i].dot(ref.normals[i]);
        ASSERT_GT(dot, 0.0) << "normal " << i << " has the other sign";
        worst = std::max(worst, std::acos(std::min(1.0, dot)));
    }
    EXPECT_LT(worst, 1e-6);
    // The result is a function of the points only, not of the thread count.
    const auto [one, many] = test::with_one_then_many_threads([&] {
        PointCloud normals_of = cloud;
        estimate_normals(normals_of);
        return normals_of;
    });
    EXPECT_EQ(one.normals, many.normals);
    EXPECT_EQ(one.normals, ours.normals);
}

}  // namespace
}  // namespace gmf::geometry
