// SPDX-License-Identifier: MIT
// `3dregnet`, the original 3DRegNet: shapes, the regression head's frame, its solvers.
#include "gmf/models/backbones/regnet3d.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "gmf/core/error.hpp"
#include "gmf/models/backbone.hpp"
#include "gmf/models/nn/geometry.hpp"
#include "models/small_backbone_config.hpp"

namespace gmf::models {
namespace {

BackboneInput regnet3d_input(int64_t b, int64_t n, uint64_t seed) {
    torch::manual_seed(seed);
    const torch::Tensor src = torch::rand({b, n, 3}) * 2 + 1;
    return BackboneInput::from_points(src, src * 0.5 - 0.4 + 0.01 * torch::randn({b, n, 3}));
}

TEST(RegNet3D, ShapesAndTheRegressionHeadOfThePaper) {
    // Default size: 13 pooled rows × 128 → 3×3 conv, stride (1, 2) → 8 × 11 × 63 → FC 256 → 6.
    RegNet3D full;
    EXPECT_EQ(full->resnet.size(), 12u);
    EXPECT_EQ(full->regression_fc->weight.sizes(), (std::vector<int64_t>{256, 8 * 11 * 63}));
    EXPECT_EQ(full->regression_out->weight.sizes(), (std::vector<int64_t>{6, 256}));

    RegNet3D model(RegNet3DOptions().num_blocks(3).num_channels(16));
    model->train();
    const BackboneInput in = regnet3d_input(2, 40, 1);
    const BackboneOutput out = model->forward(in);
    EXPECT_EQ(out.features.sizes(), (std::vector<int64_t>{2, 16, 40}));
    EXPECT_EQ(out.logits.sizes(), (std::vector<int64_t>{2, 40}));
    ASSERT_TRUE(out.T_regressed.defined());
    ASSERT_EQ(out.T_regressed.sizes(), (std::vector<int64_t>{2, 4, 4}));
    for (int64_t b = 0; b < 2; ++b) {
        const torch::Tensor R = out.T_regressed[b].narrow(0, 0, 3).narrow(1, 0, 3);
        EXPECT_LT((R.matmul(R.t()) - torch::eye(3)).abs().max().item<double>(), 1e-5);
        EXPECT_NEAR(torch::det(R).item<double>(), 1.0, 1e-5);
        EXPECT_TRUE(torch::equal(out.T_regressed[b][3], torch::tensor({0.f, 0.f, 0.f, 1.f})));
    }
}

TEST(RegNet3D, PoseIsExpressedInTheInputFrame) {
    const BackboneInput in = regnet3d_input(1, 30, 2);
    const torch::Tensor mu_p = in.src.mean(1)[0], mu_q = in.tgt.mean(1)[0];
    // ω = 0, t_c = 0: the centred clouds coincide, so t = μ_q − μ_p.
    torch::Tensor T = regnet3d_pose_to_transform(torch::zeros({1, 6}), in)[0];
    EXPECT_TRUE(torch::allclose(T.narrow(0, 0, 3).narrow(1, 0, 3), torch::eye(3)));
    EXPECT_TRUE(torch::allclose(T.narrow(0, 0, 3).select(1, 3), mu_q - mu_p, 1e-5, 1e-6));
    // ω = (0, 0, π/2): R is the quarter turn about z; t = t_c + μ_q − R μ_p.
    const torch::Tensor pose = torch::tensor({0.f, 0.f, float(M_PI / 2), 0.1f, -0.2f, 0.3f});
    T = regnet3d_pose_to_transform(pose.view({1, 6}), in)[0];
    const torch::Tensor Rz = torch::tensor({0.f, -1.f, 0.f, 1.f, 0.f, 0.f, 0.f, 0.f, 1.f}).view({3, 3});
    const torch::Tensor R = T.narrow(0, 0, 3).narrow(1, 0, 3);
    EXPECT_LT((R - Rz).abs().max().item<double>(), 1e-6);
    const torch::Tensor t = pose.narrow(0, 3, 3) + mu_q - Rz.matmul(mu_p);
    EXPECT_LT((T.narrow(0, 0, 3).select(1, 3) - t).abs().max().item<double>(), 1e-5);
}

TEST(RegNet3D, InferReturnsTheRegressionOrTheWeightedSVD) {
    for (auto solver : {RegNet3DSolver::kRegression, RegNet3DSolver::kWeightedSVD}) {
        RegNet3D model(RegNet3DOptions().num_blocks(2).num_channels(8).solver(solver));
        model->eval();
        torch::NoGradGuard no_grad;
        const BackboneInput in = regnet3d_input(1, 30, 3);
        const BackboneOutput out = model->infer(in);
        ASSERT_EQ(out.status.size(), 1u);
        EXPECT_EQ(out.inlier_mask.sizes(), (std::vector<int64_t>{1, 30}));
        if (solver == RegNet3DSolver::kRegression) {
            EXPECT_TRUE(out.status[0].valid);
            EXPECT_TRUE(torch::allclose(out.T_tgt_src, out.T_regressed));
            // The mask is the residual test under that transform.
            const torch::Tensor res = (transform_points(out.T_tgt_src.to(torch::kFloat64),
                                                        in.src.to(torch::kFloat64)) -
                                       in.tgt.to(torch::kFloat64))
                                          .norm(2, -1);
            EXPECT_TRUE(torch::equal(out.inlier_mask, res < 0.10));
        } else {
            // The classifier's own weights decide: a valid solve or a named reason.
            EXPECT_TRUE(out.status[0].valid || !out.status[0].reason.empty());
        }
    }
}

TEST(RegNet3D, GradientsReachTheRegressionHeadAndTheClassifier) {
    RegNet3D model(RegNet3DOptions().num_blocks(2).num_channels(8));
    model->train();
    const BackboneInput in = regnet3d_input(2, 20, 4);
    const BackboneOutput out = model->forward(in);
    (transform_points(out.T_regressed, in.src) - in.tgt).pow(2).mean().backward();
    EXPECT_GT(model->regression_out->weight.grad().abs().sum().item<double>(), 0.0);
    EXPECT_GT(model->regression_conv->weight.grad().abs().sum().item<double>(), 0.0);
    EXPECT_GT(model->layer0->weight.grad().abs().sum().item<double>(), 0.0);
    model->zero_grad();
    model->forward(in).logits.sum().backward();
    EXPECT_GT(model->classification->weight.grad().abs().sum().item<double>(), 0.0);
}

TEST(RegNet3D, MadeByName) {
    const auto b = make_backbone("3dregnet", test::small_backbone_config(4, 8));
    auto* r = dynamic_cast<RegNet3DImpl*>(b.get());
    ASSERT_NE(r, nullptr);
    EXPECT_EQ(r->resnet.size(), 4u);
    EXPECT_THROW(RegNet3D(RegNet3DOptions().in_dim(9)), InvalidArgument);
}

}  // namespace
}  // namespace gmf::models
