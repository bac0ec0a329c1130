// SPDX-License-Identifier: MIT
// Rendering a cloud into a virtual camera (GMF's texture-missing mode): a real 3DMatch fragment
// rendered from its reference camera reproduces that camera's depth image; shading, colours,
// z-buffering, the default camera and bad input on small hand-made clouds.
#include "gmf/geometry/point_render.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "gmf/core/error.hpp"
#include "gmf/io/point_cloud_io.hpp"
#include "gmf/io/rgbd.hpp"
#include "test_data.hpp"

namespace gmf::geometry {
namespace {

using ::testing::HasSubstr;

// A 1 m x 1 m grid of points at depth z, spacing h, facing the camera.
PointCloud render_test_plane(double z, double h = 0.01) {
    PointCloud c;
    for (double y = -0.5; y <= 0.5 + 1e-9; y += h) {
        for (double x = -0.5; x <= 0.5 + 1e-9; x += h) c.points.emplace_back(x, y, z);
    }
    return c;
}

TEST(PointRender, RealFragmentFromItsReferenceCameraMatchesThatCamerasDepth) {
    // cloud_bin_0 of 7-scenes-redkitchen is expressed in the camera of frame 0 (SOURCES.md §1):
    // its render from the identity pose must agree with frame 0's measured depth.
    const auto frag = test::real_data(
        "3dmatch_fragments_redkitchen/geotransformer_demo_pair_0_6/cloud_bin_0.ply");
    const auto frames = test::real_data("3dmatch_rgbd_7scenes_redkitchen/rgbd-frames");
    GMF_REQUIRE_DATA(frag);
    GMF_REQUIRE_DATA(frames);
    const PointCloud cloud = io::read_point_cloud(frag);
    const io::RgbdFrame frame = io::read_rgbd_frame(frames, 0);

    const Eigen::Matrix4d T = default_virtual_camera(cloud);
    EXPECT_TRUE(T.isIdentity());
    const PointRenderResult r = render_points(cloud, T);
    EXPECT_EQ(r.image.width, 640);
    EXPECT_EQ(r.image.height, 480);
    EXPECT_GT(r.point_spacing, 0.001);
    EXPECT_LT(r.point_spacing, 0.03);
    EXPECT_GT(r.coverage, 0.6);

    std::vector<double> dz;
    for (int y = 0; y < 480; ++y) {
        for (int x = 0; x < 640; ++x) {
            const float a = r.depth.at(x, y), b = frame.depth.at(x, y);
            if (a > 0 && b > 0) dz.push_back(std::abs(double(a) - b));
        }
    }
    ASSERT_GT(dz.size(), 100000u);
    std::nth_element(dz.begin(), dz.begin() + dz.size() / 2, dz.end());
    EXPECT_LT(dz[dz.size() / 2], 0.02) << "median |z_render - z_frame| over " << dz.size() << " px";

    // Shaded, not flat: a fragment of a kitchen has many surface orientations.
    std::vector<int> hist(8, 0);
    for (int y = 0; y < 480; ++y) {
        for (int x = 0; x < 640; ++x) {
            if (r.depth.at(x, y) > 0) ++hist[r.image.at(x, y)[0] / 32];
        }
    }
    EXPECT_GE(std::count_if(hist.begin(), hist.end(), [](int n) { return n > 1000; }), 4);
}

TEST(PointRender, PlaneFacingTheCameraIsLitFullyAndFillsItsFootprint) {
    PointRenderOptions o;
    o.intrinsics = {100, 100, 100.0, 100.0, 49.5, 49.5};
    const PointRenderResult r = render_points(render_test_plane(2.0), Eigen::Matrix4d::Identity(), o);
    // The plane spans ±0.5 m at 2 m: ±25 px around the centre, without holes.
    EXPECT_NEAR(r.point_spacing, 0.01, 1e-6);
    for (int y = 30; y < 70; ++y) {
        for (int x = 30; x < 70; ++x) {
            ASSERT_GT(r.depth.at(x, y), 0.0f) << x << "," << y;
            EXPECT_NEAR(r.depth.at(x, y), 2.0f, 1e-6);
        }
    }
    EXPECT_EQ(r.depth.at(5, 5), 0.0f);
    // Normal along the view ray at the centre: ambient + (1 - ambient) * 1.
    EXPECT_GE(r.image.at(50, 50)[0], 250);
    EXPECT_NEAR(r.coverage, 51.0 * 51.0 / 1e4, 0.03);
}

TEST(PointRender, ColoursAndTheZBufferKeepTheNearestPoint) {
    PointCloud near = render_test_plane(1.0), far = render_test_plane(3.0);
    PointCloud both;
    for (const auto& p : far.points) both.points.push_back(p), both.colors.emplace_back(0, 0, 1);
    for (const auto& p : near.points) both.points.push_back(p), both.colors.emplace_back(1, 0, 0);
    PointRenderOptions o;
    o.intrinsics = {80, 60, 60.0, 60.0, 39.5, 29.5};
    const PointRenderResult r = render_points(both, Eigen::Matrix4d::Identity(), o);
    const std::uint8_t* c = r.image.at(40, 30);
    EXPECT_EQ(c[0], 255);
    EXPECT_EQ(c[2], 0);
    EXPECT_NEAR(r.depth.at(40, 30), 1.0f, 1e-6);

    o.use_colors = false;  // shading instead: grey
    const PointRenderResult g = render_points(both, Eigen::Matrix4d::Identity(), o);
    EXPECT_EQ(g.image.at(40, 30)[0], g.image.at(40, 30)[2]);
}

TEST(PointRender, DefaultCameraSeesACloudThatTheOriginCameraDoesNot) {
    // A plane behind the origin, lying across the z axis: the identity would see nothing.
    PointCloud c = render_test_plane(-4.0);
    EXPECT_THROW(render_points(c, Eigen::Matrix4d::Identity()), InvalidArgument);
    const Eigen::Matrix4d T = default_virtual_camera(c);
    EXPECT_FALSE(T.isIdentity());
    const PointRenderResult r = render_points(c, T);
    EXPECT_EQ(r.projected, c.size());  // the whole plane fits in the view
    EXPECT_GT(r.coverage, 0.2);
}

TEST(PointRender, BadInputIsAClearError) {
    PointCloud empty;
    EXPECT_THROW(render_points(empty, Eigen::Matrix4d::Identity()), InvalidArgument);
    PointCloud nan = render_test_plane(1.0);
    nan.points[3].x() = std::nan("");
    EXPECT_THROW(render_points(nan, Eigen::Matrix4d::Identity()), Error);
    PointRenderOptions o;
    o.splat_scale = 0;
    try {
        render_points(render_test_plane(1.0), Eigen::Matrix4d::Identity(), o);
        FAIL() << "no error";
    } catch (const InvalidArgument& e) {
        EXPECT_THAT(e.what(), HasSubstr("splat_scale"));
    }
    Eigen::Matrix4d behind = Eigen::Matrix4d::Identity();
    behind(2, 3) = -10;
    try {
        render_points(render_test_plane(1.0), behind);
        FAIL() << "no error";
    } catch (const InvalidArgument& e) {
        EXPECT_THAT(e.what(), HasSubstr("behind the camera"));
    }
}

}  // namespace
}  // namespace gmf::geometry
