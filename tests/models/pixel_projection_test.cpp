// SPDX-License-Identifier: MIT
// Each end point's pixel (models/pixel_projection.hpp): the pinhole formula with pixel centres at
// integers, the normalised grid_sample coordinates, the unseen rule (behind the camera, outside the
// photo) and the bilinear sampling that reads a pixel's colour back exactly at its centre.
#include <gtest/gtest.h>

#include <vector>

#include "gmf/core/error.hpp"
#include "gmf/models/pixel_projection.hpp"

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

}  // namespace
}  // namespace gmf::models
