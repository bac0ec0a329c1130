// SPDX-License-Identifier: MIT
#include "gmf/geometry/camera.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "estimators/test_scene.hpp"
#include "gmf/core/error.hpp"
#include "gmf/core/rng.hpp"
#include "gmf/geometry/kdtree.hpp"
#include "gmf/io/image.hpp"
#include "gmf/io/pcd.hpp"
#include "gmf/io/ply.hpp"
#include "gmf/io/rgbd.hpp"
#include "io/io_test_util.hpp"
#include "test_data.hpp"

namespace gmf::geometry {
namespace {

using gmf::test::throws_with;

PinholeIntrinsics small_K() {
    PinholeIntrinsics K;
    K.width = 64;
    K.height = 48;
    K.fx = 64.0;  // a power of two: the border tests below compute u exactly
    K.fy = 55.0;
    K.cx = 31.5;
    K.cy = 23.0;
    return K;
}

// Random depths in [0.3, 5] m with every 7th pixel invalid (0).
DepthImage random_depth(int w, int h, std::uint64_t seed) {
    Rng rng(seed);
    DepthImage d;
    d.width = w;
    d.height = h;
    for (int i = 0; i < w * h; ++i) {
        d.data.push_back(i % 7 == 3 ? 0.0f : static_cast<float>(rng.uniform(0.3, 5.0)));
    }
    return d;
}

TEST(BackProject, KnownPixelAndRowMajorOrder) {
    const PinholeIntrinsics K = small_K();
    DepthImage d;
    d.width = 64;
    d.height = 48;
    d.data.assign(64 * 48, 0.0f);
    d.at(10, 20) = 2.0f;
    d.at(63, 0) = 1.0f;
    d.at(0, 47) = 4.0f;
    const PointCloud c = back_project(d, K);
    ASSERT_EQ(c.size(), 3u);
    EXPECT_FALSE(c.has_colors());
    // Row-major: (63, 0) first, then (10, 20), then (0, 47).
    EXPECT_NEAR(c.points[0].x(), (63 - 31.5) * 1.0 / 64.0, 1e-15);
    EXPECT_NEAR(c.points[0].y(), (0 - 23.0) * 1.0 / 55.0, 1e-15);
    EXPECT_EQ(c.points[0].z(), 1.0);
    EXPECT_NEAR(c.points[1].x(), (10 - 31.5) * 2.0 / 64.0, 1e-15);
    EXPECT_NEAR(c.points[1].y(), (20 - 23.0) * 2.0 / 55.0, 1e-15);
    EXPECT_EQ(c.points[1].z(), 2.0);
    EXPECT_NEAR(c.points[2].x(), (0 - 31.5) * 4.0 / 64.0, 1e-15);
    EXPECT_NEAR(c.points[2].y(), (47 - 23.0) * 4.0 / 55.0, 1e-15);
}

TEST(BackProject, ProjectRoundTripLandsOnThePixel) {
    const PinholeIntrinsics K = small_K();
    const DepthImage d = random_depth(64, 48, 9);
    ColorImage color;
    color.width = 64;
    color.height = 48;
    for (int i = 0; i < 64 * 48 * 3; ++i) color.data.push_back(static_cast<std::uint8_t>(i % 251));
    const PointCloud c = back_project(d, K, &color);
    std::size_t valid = 0;
    for (float v : d.data) valid += v > 0;
    ASSERT_EQ(c.size(), valid);
    ASSERT_EQ(c.colors.size(), valid);
    std::size_t k = 0;
    for (int y = 0; y < 48; ++y) {
        for (int x = 0; x < 64; ++x) {
            if (!(d.at(x, y) > 0)) continue;
            const Eigen::Vector3d& p = c.points[k];
            EXPECT_EQ(p.z(), double(d.at(x, y)));
            Eigen::Vector2d uv(-1, -1);
            ASSERT_TRUE(project(K, p, &uv)) << x << "," << y;
            EXPECT_NEAR(uv.x(), x, 1e-9);
            EXPECT_NEAR(uv.y(), y, 1e-9);
            const std::uint8_t* rgb = color.at(x, y);
            EXPECT_EQ(c.colors[k], Eigen::Vector3d(rgb[0] / 255.0, rgb[1] / 255.0, rgb[2] / 255.0));
            // Any point on the same ray projects to the same pixel.
            ASSERT_TRUE(project(K, 3.7 * p, &uv));
            EXPECT_NEAR(uv.x(), x, 1e-9);
            ++k;
        }
    }
}

TEST(BackProject, StrideAndMaxDepth) {
    const PinholeIntrinsics K = small_K();
    const DepthImage d = random_depth(64, 48, 4);
    const PointCloud all = back_project(d, K);
    const PointCloud every2 = back_project(d, K, nullptr, 2);
    std::size_t expect2 = 0, near = 0;
    for (int y = 0; y < 48; ++y) {
        for (int x = 0; x < 64; ++x) {
            if (d.at(x, y) > 0 && x % 2 == 0 && y % 2 == 0) ++expect2;
            if (d.at(x, y) > 0 && d.at(x, y) <= 2.0f) ++near;
        }
    }
    EXPECT_EQ(every2.size(), expect2);
    const PointCloud cut = back_project(d, K, nullptr, 1, 2.0);
    EXPECT_EQ(cut.size(), near);
    for (const auto& p : cut.points) EXPECT_LE(p.z(), 2.0);
    EXPECT_LT(cut.size(), all.size());
    // NaN and negative depths are invalid, like 0.
    DepthImage bad = d;
    bad.data[0] = std::nanf("");
    bad.data[1] = -1.0f;
    bad.data[2] = std::numeric_limits<float>::infinity();
    std::size_t lost = (d.data[0] > 0) + (d.data[1] > 0) + (d.data[2] > 0);
    EXPECT_EQ(back_project(bad, K).size(), all.size() - lost);
}

TEST(Project, BehindOutsideAndBorders) {
    const PinholeIntrinsics K = small_K();
    Eigen::Vector2d uv(7, 7);
    EXPECT_FALSE(project(K, Eigen::Vector3d(0, 0, -1), &uv));
    EXPECT_FALSE(project(K, Eigen::Vector3d(0, 0, 0), &uv));
    EXPECT_EQ(uv, Eigen::Vector2d(7, 7));  // untouched
    // u = fx x / z + cx: x = (u - cx) z / fx.
    const auto at_u = [&](double u) { return Eigen::Vector3d((u - K.cx) / K.fx, 0.0, 1.0); };
    EXPECT_TRUE(project(K, at_u(-0.5), &uv));
    EXPECT_NEAR(uv.x(), -0.5, 1e-12);
    EXPECT_FALSE(project(K, at_u(-0.5000001), &uv));
    EXPECT_TRUE(project(K, at_u(63.4999), &uv));
    EXPECT_FALSE(project(K, at_u(63.5), &uv));
    EXPECT_FALSE(project(K, Eigen::Vector3d(0, (48 - K.cy) / K.fy, 1.0), &uv));
}

TEST(BackProject, RejectsMismatchedInputsNamingBothSizes) {
    const PinholeIntrinsics K = small_K();
    const DepthImage d = random_depth(64, 48, 1);
    PinholeIntrinsics vga;  // 640x480
    EXPECT_TRUE((throws_with<InvalidArgument>(
        [&] { back_project(d, vga); }, {"intrinsics are for 640x480", "depth image is 64x48"})));
    ColorImage small;
    small.width = 32;
    small.height = 24;
    small.data.assign(32 * 24 * 3, 0);
    EXPECT_TRUE((throws_with<InvalidArgument>([&] { back_project(d, K, &small); },
                                              {"colour image 32x24", "depth image 64x48"})));
    DepthImage short_data = d;
    short_data.data.pop_back();
    EXPECT_TRUE((throws_with<InvalidArgument>([&] { back_project(short_data, K); },
                                              {"64x48", "3071 values"})));
    EXPECT_TRUE(
        (throws_with<InvalidArgument>([&] { back_project(d, K, nullptr, 0); }, {"stride = 0"})));
    EXPECT_TRUE((throws_with<InvalidArgument>([&] { back_project(d, K, nullptr, 1, -1.0); },
                                              {"max_depth"})));
    PinholeIntrinsics zero = K;
    zero.fx = 0;
    EXPECT_TRUE((throws_with<InvalidArgument>([&] { back_project(d, zero); }, {"fx, fy > 0"})));
}

// SOURCES.md: 3DMatch fragment cloud_bin_k is expressed in the camera frame of frame 50k, so
// frame 0's depth (millimetres, 585/320/240) back-projected with no transform must lie on
// cloud_bin_0. This ties together the depth scale, the intrinsics reader, the pixel-centre
// convention and the PLY/PCD readers.
//
// GeoTransformer's cloud_bin_0.ply is voxel-downsampled (~2.5 cm), so the distance from a dense
// back-projected point to its nearest fragment point is bounded below by the sample spacing
// (10.7 mm median, measured): the check measures the other way, each fragment point against the
// dense back-projection (7.7 mm). The full-resolution fragment (MAC's cloud_bin_0.pcd) is dense
// enough for the forward direction (3.8 mm, as SOURCES.md says).
TEST(BackProject, RealFrameZeroLandsOnFragmentZero) {
    const auto frames = gmf::test::real_data("3dmatch_rgbd_7scenes_redkitchen/rgbd-frames");
    const auto frag = gmf::test::real_data(
        "3dmatch_fragments_redkitchen/geotransformer_demo_pair_0_6/cloud_bin_0.ply");
    GMF_REQUIRE_DATA(frames);
    GMF_REQUIRE_DATA(frag);
    const PinholeIntrinsics K = io::read_intrinsics(frames / "camera-intrinsics.txt");
    const DepthImage depth = io::read_depth_png(frames / "frame-000000.depth.png");
    const PointCloud cloud = back_project(depth, K);
    ASSERT_GT(cloud.size(), 270000u);  // 640 x 480 minus 33257 invalid pixels
    const PointCloud bin0 = io::read_ply(frag);
    const double median = test::median_nn_distance(bin0, cloud);
    EXPECT_LT(median, 0.01) << "median NN distance " << median << " m";

    // The check fails for a wrong convention or input: a 10-pixel shift of the principal point
    // (17.5 mm measured), depth read at scale 1100 instead of 1000 (128 mm), or the depth of
    // frame 300, which is cloud_bin_6's view (249 mm).
    PinholeIntrinsics shifted = K;
    shifted.cx += 10;
    EXPECT_GT(test::median_nn_distance(bin0, back_project(depth, shifted)), 0.012);
    const DepthImage scaled = io::read_depth_png(frames / "frame-000000.depth.png", 1100.0);
    EXPECT_GT(test::median_nn_distance(bin0, back_project(scaled, K)), 0.05);
    const DepthImage other = io::read_depth_png(frames / "frame-000300.depth.png");
    EXPECT_GT(test::median_nn_distance(bin0, back_project(other, K)), 0.1);

    const auto full =
        gmf::test::real_data("3dmatch_fragments_redkitchen/mac_demo_pair_0_7/cloud_bin_0.pcd");
    GMF_REQUIRE_DATA(full);
    const double median_full =
        test::median_nn_distance(back_project(depth, K, nullptr, 2), io::read_pcd(full));
    EXPECT_LT(median_full, 0.005) << "median NN distance " << median_full << " m";
}

}  // namespace
}  // namespace gmf::geometry
