// SPDX-License-Identifier: MIT
// Free space (geometry/free_space.hpp): a point in front of the recorded surface by more than the
// margin violates, one at or behind it does not, one outside the view is not seen; the nearest
// surface of a depth edge is its near side within the window.
#include "gmf/geometry/free_space.hpp"

#include <gtest/gtest.h>

#include "gmf/core/error.hpp"

namespace gmf::geometry {
namespace {

PinholeIntrinsics free_space_camera() {
    PinholeIntrinsics K;
    K.width = 40;
    K.height = 30;
    K.fx = K.fy = 40;
    K.cx = 20;
    K.cy = 15;
    return K;
}

DepthImage free_space_wall(float z) {
    DepthImage d;
    d.width = 40;
    d.height = 30;
    d.data.assign(40 * 30, z);
    return d;
}

TEST(FreeSpace, InFrontViolatesBehindAndOutsideDoNot) {
    const PinholeIntrinsics K = free_space_camera();
    const DepthImage wall = nearest_surface(free_space_wall(3.0f), 2);
    const std::vector<Eigen::Vector3d> points = {
        {0, 0, 2.0},    // 1 m in front of the wall: seen-through space
        {0, 0, 2.95},   // within the 10 cm margin
        {0, 0, 4.0},    // behind the wall: occluded, allowed
        {100, 0, 3.0},  // outside the image: not seen
        {0, 0, -1.0}};  // behind the camera: not seen
    const FreeSpaceCheck c = free_space_check(points, wall, K);
    EXPECT_EQ(c.seen, 3u);
    EXPECT_EQ(c.violating, 1u);
    EXPECT_NEAR(c.violation(), 1.0 / 3.0, 1e-12);
    FreeSpaceOptions loose;
    loose.margin = 1.5;
    EXPECT_EQ(free_space_check(points, wall, K, loose).violating, 0u);
    EXPECT_EQ(free_space_check({}, wall, K).violation(), 0.0);
}

TEST(FreeSpace, TheNearestSurfaceIsTheNearSideOfAnEdge) {
    DepthImage d = free_space_wall(3.0f);
    for (int y = 0; y < d.height; ++y) {
        for (int x = 0; x < 20; ++x) d.at(x, y) = 1.0f;  // a near object on the left half
    }
    d.at(35, 10) = 0.0f;  // a hole: no depth, skipped by the minimum
    const DepthImage s = nearest_surface(d, 2);
    EXPECT_EQ(s.at(21, 5), 1.0f);   // two pixels right of the edge: the object's depth
    EXPECT_EQ(s.at(22, 5), 3.0f);   // three: the wall's
    EXPECT_EQ(s.at(35, 10), 3.0f);  // a hole takes its neighbours'
    EXPECT_EQ(nearest_surface(d, 0).at(35, 10), 0.0f);
    // A point beside the edge on the wall side is compared with the near side, so a correct
    // alignment does not violate at the silhouette; far from the edge it would.
    const PinholeIntrinsics K = free_space_camera();
    const Eigen::Vector3d beside(0.05, 0, 2.0);  // pixel x = 21, at 2 m
    EXPECT_EQ(free_space_check({beside}, s, K).violating, 0u);
    EXPECT_EQ(free_space_check({beside}, nearest_surface(d, 0), K).violating, 1u);
}

TEST(FreeSpace, BadInputIsNamed) {
    const PinholeIntrinsics K = free_space_camera();
    FreeSpaceOptions o;
    o.margin = -1;
    try {
        free_space_check({}, free_space_wall(1.0f), K, o);
        FAIL() << "no throw";
    } catch (const InvalidArgument& e) {
        EXPECT_NE(std::string(e.what()).find("margin"), std::string::npos) << e.what();
    }
    PinholeIntrinsics other = K;
    other.width = 80;
    EXPECT_THROW(free_space_check({}, free_space_wall(1.0f), other), InvalidArgument);
    DepthImage broken = free_space_wall(1.0f);
    broken.data.pop_back();
    EXPECT_THROW(nearest_surface(broken, 1), InvalidArgument);
}

}  // namespace
}  // namespace gmf::geometry
