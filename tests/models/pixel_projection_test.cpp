// SPDX-License-Identifier: MIT
// Each end point's pixel (models/pixel_projection.hpp): the pinhole formula with pixel centres at
// integers, the normalised grid_sample coordinates, the unseen rule (behind the camera, outside the
// photo) and the bilinear sampling that reads a pixel's colour back exactly at its centre.
#include <gtest/gtest.h>

#include <vector>

#include "gmf/core/error.hpp"
#include "gmf/io/image.hpp"
#include "gmf/io/point_cloud_io.hpp"
#include "gmf/io/rgbd.hpp"
#include "gmf/models/gmf/image_preprocessing.hpp"
#include "gmf/models/pixel_projection.hpp"
#include "test_data.hpp"

namespace gmf::models {
namespace {

// An 8×6 photo with f = 4 and the principal point at its centre pixel (3.5, 2.5).
ViewCamera pixproj_camera() {
    ViewCamera c;
    c.K.width = 8;
    c.K.height = 6;
    c.K.fx = 4;
    c.K.fy = 4;
    c.K.cx = 3.5;
    c.K.cy = 2.5;
    return c;
}

TEST(PixelProjection, PinholeFormulaAndNormalisedCoordinates) {
    // (x, y, z) = (0.75, -0.25, 2) -> u = 4·0.375 + 3.5 = 5, v = 4·(−0.125) + 2.5 = 2.
    const torch::Tensor g = project_to_grid({Eigen::Vector3d(0.75, -0.25, 2.0)}, pixproj_camera());
    ASSERT_EQ(g.sizes(), (std::vector<int64_t>{1, 2}));
    EXPECT_FLOAT_EQ(g[0][0].item<float>(), (2.0f * 5 + 1) / 8 - 1);  // 0.375
    EXPECT_FLOAT_EQ(g[0][1].item<float>(), (2.0f * 2 + 1) / 6 - 1);  // −1/6
    EXPECT_TRUE(pixel_visible(g)[0].item<bool>());
}

TEST(PixelProjection, UnseenPointsGetTheSentinel) {
    const ViewCamera cam = pixproj_camera();
    // behind, at the camera, left of pixel −½, exactly at the right edge u = W − ½, just inside −½
    const std::vector<Eigen::Vector3d> p = {{0, 0, -1}, {0, 0, 0}, {-1.0, 0, 1}, {1.0, 0, 1},
                                            {-1.0, 0, 1.0 + 1e-9}};
    // u for (−1, 0, 1) is −0.5 (inside: [−½, W − ½)), for (1, 0, 1) it is 7.5 = W − ½ (outside).
    const torch::Tensor g = project_to_grid(p, cam);
    const torch::Tensor vis = pixel_visible(g);
    EXPECT_FALSE(vis[0].item<bool>());
    EXPECT_FALSE(vis[1].item<bool>());
    EXPECT_TRUE(vis[2].item<bool>());
    EXPECT_FLOAT_EQ(g[2][0].item<float>(), -1.0f);
    EXPECT_FALSE(vis[3].item<bool>());
    EXPECT_TRUE(vis[4].item<bool>());
    EXPECT_FLOAT_EQ(g[0][0].item<float>(), kPixelOutside);
    EXPECT_FLOAT_EQ(g[3][1].item<float>(), kPixelOutside);
}

TEST(PixelProjection, TensorFormEqualsVectorFormAndMovesTheCamera) {
    ViewCamera cam = pixproj_camera();
    cam.T_cam_cloud(2, 3) = 1.0;  // the cloud 1 m behind the camera's origin along z
    const std::vector<Eigen::Vector3d> p = {{0.75, -0.25, 1.0}, {0.1, 0.2, 3.0}};
    const torch::Tensor a = project_to_grid(p, cam);
    const torch::Tensor b =
        project_to_grid(torch::tensor({0.75, -0.25, 1.0, 0.1, 0.2, 3.0}).view({2, 3}), cam);
    EXPECT_TRUE(torch::equal(a, b));
    EXPECT_FLOAT_EQ(a[0][0].item<float>(), 0.375f);  // z = 2 in the camera: as the first test
}

TEST(PixelProjection, SamplingAtAPixelCentreReadsThatPixel) {
    // Colour channel c of pixel (x, y) = 100c + 10y + x.
    const torch::Tensor img = (torch::arange(3).view({3, 1, 1}) * 100 +
                               torch::arange(6).view({1, 6, 1}) * 10 + torch::arange(8).view({1, 1, 8}))
                                  .to(torch::kFloat32)
                                  .unsqueeze(0)
                                  .set_requires_grad(true);
    const torch::Tensor g = project_to_grid({Eigen::Vector3d(0.75, -0.25, 2.0),  // pixel (5, 2)
                                             Eigen::Vector3d(0, 0, -1),          // behind
                                             Eigen::Vector3d(-1.0, -0.6, 1.0)},  // (−0.5, 0.1)
                                            pixproj_camera())
                                .unsqueeze(0);
    const torch::Tensor s = sample_at_pixels(img, g);
    ASSERT_EQ(s.sizes(), (std::vector<int64_t>{1, 3, 3}));
    for (int c = 0; c < 3; ++c) {
        EXPECT_FLOAT_EQ(s[0][c][0].item<float>(), 100.0f * c + 25);
        EXPECT_FLOAT_EQ(s[0][c][1].item<float>(), 0.0f);
    }
    // Half a pixel left of pixel 0: clamped to the border column, v = 0.1 between rows 0 and 1.
    EXPECT_NEAR(s[0][0][2].item<float>(), 0.1f * 10, 1e-5);
    s.sum().backward();
    EXPECT_FLOAT_EQ(img.grad()[0][0][2][5].item<float>(), 1.0f);  // the visible sample's pixel
    EXPECT_FLOAT_EQ(img.grad().sum().item<float>(), 3 * 2.0f);     // two visible samples per channel
}

TEST(PixelProjection, BadCameraIsAnError) {
    ViewCamera cam = pixproj_camera();
    cam.K.fx = 0;
    EXPECT_THROW(project_to_grid({Eigen::Vector3d(0, 0, 1)}, cam), InvalidArgument);
    EXPECT_THROW(sample_at_pixels(torch::zeros({1, 3, 4, 4}), torch::zeros({2, 5, 2})),
                 InvalidArgument);
}

// Real 7-scenes-redkitchen data (read, never trained on): fragment 6 mapped into fragment 0 by the
// ground truth. A surface point seen in both reference views (frames 0 and 300, each fragment in
// its own view's camera) must read about the same colour in the two 160×120 encoder inputs, much
// closer than random pairs of visible points do: this checks the projection convention (K alone,
// pixel centres at integers) on the real layout.
TEST(PixelProjection, RealFragmentsReadTheSameColourAtTheSamePoint) {
    GMF_REQUIRE_DATA(test::real_pair06_dir());
    GMF_REQUIRE_DATA(test::real_pair06_frames());
    const test::RealPair06 pair = test::load_real_pair06();
    const PointCloud& c6 = pair.src;
    const Eigen::Matrix4d& T = pair.T_tgt_src;  // p_0 = T p_6
    const ColorImage& im0 = pair.tgt_frame.color;
    const ColorImage& im6 = pair.src_frame.color;
    ViewCamera cam;
    cam.K = io::read_intrinsics(pair.frames / "camera-intrinsics.txt", im0.width, im0.height);
    std::vector<Eigen::Vector3d> p6, p0;
    for (size_t i = 0; i < c6.points.size(); i += 5) {
        p6.push_back(c6.points[i]);
        p0.push_back(T.topLeftCorner<3, 3>() * c6.points[i] + T.topRightCorner<3, 1>());
    }
    const torch::Tensor g6 = project_to_grid(p6, cam).unsqueeze(0);
    const torch::Tensor g0 = project_to_grid(p0, cam).unsqueeze(0);
    const torch::Tensor rgb6 = sample_at_pixels(image_tensor(im6).unsqueeze(0), g6)[0];  // [3, N]
    const torch::Tensor rgb0 = sample_at_pixels(image_tensor(im0).unsqueeze(0), g0)[0];
    // A fragment fuses 50 frames: most of it, not all, is in its first frame's view.
    EXPECT_GT(pixel_visible(g6).to(torch::kFloat).mean().item<double>(), 0.8);
    const torch::Tensor both = pixel_visible(g6)[0] & pixel_visible(g0)[0];
    const int64_t n = both.sum().item<int64_t>();
    ASSERT_GT(n, 500) << "points of fragment 6 seen in both views";
    const torch::Tensor a = rgb6.index({torch::indexing::Slice(), both});
    const torch::Tensor b = rgb0.index({torch::indexing::Slice(), both});
    const double same = (a - b).abs().mean().item<double>();
    torch::manual_seed(1);
    const double shuffled = (a - b.index({torch::indexing::Slice(), torch::randperm(n)})).abs().mean().item<double>();
    // Measured 0.196 vs 0.294 over 1498 points (the two frames differ in exposure and some points
    // are occluded in frame 0); a wrong convention (axes, frame, K) reads unrelated pixels: ~1.
    EXPECT_LT(same, 0.75 * shuffled) << "mean |Δrgb| " << same << " vs " << shuffled << " over " << n;
}

}  // namespace
}  // namespace gmf::models
