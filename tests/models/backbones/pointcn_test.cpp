// SPDX-License-Identifier: MIT
// `pointcn` (GMF's 3DRegNet) and the logit-weighted SVD solver of backbone.hpp.
#include "gmf/models/backbones/pointcn.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <string>
#include <vector>

#include "gmf/core/error.hpp"
#include "gmf/models/backbone.hpp"
#include "gmf/models/nn/geometry.hpp"
#include "models/cube_correspondences.hpp"
#include "models/small_backbone_config.hpp"

namespace gmf::models {
namespace {

using ::testing::HasSubstr;

BackboneInput pointcn_input(int64_t b, int64_t n, uint64_t seed) {
    return test_sets::shifted_copy_input(b, n, seed);
}

// A set whose first `inliers` rows satisfy q = T p exactly.
struct KnownSet {
    BackboneInput input;
    torch::Tensor T;  // [1, 4, 4]
};
KnownSet known_set(int64_t n, int64_t inliers) {
    torch::manual_seed(7);
    const torch::Tensor src = torch::rand({1, n, 3}) * 2;
    const double c = std::cos(0.4), s = std::sin(0.4);
    const torch::Tensor T = torch::tensor({c, -s, 0.0, 0.5, s, c, 0.0, -0.2, 0.0, 0.0, 1.0, 0.1,
                                           0.0, 0.0, 0.0, 1.0},
                                          torch::kFloat32)
                                .view({1, 4, 4});
    torch::Tensor tgt = transform_points(T, src);
    tgt.narrow(1, inliers, n - inliers).copy_(torch::rand({1, n - inliers, 3}) * 2);
    return {BackboneInput::from_points(src, tgt), T};
}

TEST(PointCN, ShapesAndCheckpointKeys) {
    PointCN model(PointCNOptions().num_layers(2).num_channels(16));
    const BackboneInput in = pointcn_input(2, 50, 1);
    model->train();
    const BackboneOutput out = model->forward(in);
    EXPECT_EQ(out.features.sizes(), (std::vector<int64_t>{2, 16, 50}));
    EXPECT_EQ(out.logits.sizes(), (std::vector<int64_t>{2, 50}));
    EXPECT_FALSE(out.similarity.defined());  // BCE only: no spectral-matching matrix
    EXPECT_FALSE(out.T_regressed.defined());

    std::set<std::string> keys;
    for (const auto& p : model->named_parameters()) keys.insert(p.key());
    const std::set<std::string> expected = {
        "layer0.weight", "layer0.bias",
        "blocks.PointCN_layer_0.0.weight", "blocks.PointCN_layer_0.0.bias",
        "blocks.PointCN_layer_0.2.weight", "blocks.PointCN_layer_0.2.bias",
        "blocks.PointCN_layer_1.0.weight", "blocks.PointCN_layer_1.0.bias",
        "blocks.PointCN_layer_1.2.weight", "blocks.PointCN_layer_1.2.bias",
        "classification.0.weight", "classification.0.bias",
        "classification.2.weight", "classification.2.bias",
        "classification.4.weight", "classification.4.bias"};
    EXPECT_EQ(keys, expected);  // no NonLocal block, and context norm has no parameters
}

TEST(PointCN, ContextNormRemovesAConstantShiftOfTheInput) {
    // Conv → context norm: a constant added to every correspondence's 6-d input shifts each
    // channel by a constant, which the per-set normalisation removes; PointDSC's PointCN (no
    // context norm) sees it.
    for (bool cn : {true, false}) {
        PointCN model(PointCNOptions().num_layers(2).num_channels(16).context_norm(cn));
        model->eval();
        torch::NoGradGuard no_grad;
        BackboneInput in = pointcn_input(1, 40, 2);
        const torch::Tensor a = model->forward(in).logits;
        in.corr = in.corr + torch::tensor({0.5f, -1.0f, 2.0f, 0.3f, 0.0f, -0.7f});
        const torch::Tensor b = model->forward(in).logits;
        const double diff = (a - b).abs().max().item<double>();
        if (cn) {
            EXPECT_LT(diff, 1e-4);
        } else {
            EXPECT_GT(diff, 1e-2);
        }
    }
}

TEST(PointCN, GradientsReachEveryBlock) {
    PointCN model(PointCNOptions().num_layers(2).num_channels(16));
    model->train();
    model->forward(pointcn_input(2, 30, 3)).logits.pow(2).mean().backward();
    for (const auto& p : model->named_parameters()) {
        ASSERT_TRUE(p.value().grad().defined()) << p.key();
        // A bias in front of a context norm is a per-channel constant it removes: no gradient.
        if (p.key().find("weight") == std::string::npos) continue;
        EXPECT_GT(p.value().grad().abs().sum().item<double>(), 0.0) << p.key();
    }
}

TEST(PointCN, RegisteredByName) {
    const auto names = backbone_names();
    for (const char* n : {"pointcn", "pointdsc", "3dregnet"}) {
        EXPECT_NE(std::find(names.begin(), names.end(), n), names.end()) << n;
    }
    BackboneConfig c = test::small_backbone_config(3, 8);
    c.inlier_threshold = 0.2;
    const auto b = make_backbone("pointcn", c);
    auto* p = dynamic_cast<PointCNImpl*>(b.get());
    ASSERT_NE(p, nullptr);
    EXPECT_EQ(p->pointcn.size(), 3u);
    EXPECT_EQ(p->options.solver().inlier_threshold, 0.2);
    try {
        make_backbone("pointnet");
        FAIL() << "no error";
    } catch (const InvalidArgument& e) {
        EXPECT_THAT(e.what(), HasSubstr("unknown backbone 'pointnet'"));
        EXPECT_THAT(e.what(), HasSubstr("pointcn"));
    }
}

TEST(WeightedSVD, RecoversTheTransformFromInlierLogits) {
    const KnownSet s = known_set(60, 20);
    BackboneOutput out;
    // Positive logits on the inliers only: relu(tanh) gives the outliers weight 0.
    out.logits = torch::full({1, 60}, -3.0f);
    out.logits.narrow(1, 0, 20).fill_(2.0f);
    solve_weighted_svd(s.input, WeightedSVDOptions(), &out);
    ASSERT_EQ(out.status.size(), 1u);
    EXPECT_TRUE(out.status[0].valid) << out.status[0].reason;
    EXPECT_LT((out.T_tgt_src - s.T).abs().max().item<double>(), 1e-5);
    EXPECT_EQ(out.inlier_mask.sizes(), (std::vector<int64_t>{1, 60}));
    EXPECT_TRUE(out.inlier_mask[0].narrow(0, 0, 20).all().item<bool>());
    // The differentiable form gives the same transform.
    EXPECT_LT((weighted_svd_transform(s.input, out.logits) - s.T).abs().max().item<double>(),
              1e-4);
}

TEST(WeightedSVD, EqualsTheNeighbourhoodProcrustesWithoutItsNxNMatrix) {
    // The O(N) form must compute what nn/geometry's weighted_procrustes (diag(w), O(N²)) does,
    // gradients included.
    const BackboneInput in = pointcn_input(2, 50, 9);
    const torch::Tensor logits = torch::randn({2, 50}, torch::requires_grad());
    const torch::Tensor fast = weighted_svd_transform(in, logits);
    const torch::Tensor ref = weighted_procrustes(in.src, in.tgt, inlier_weights(logits));
    EXPECT_LT((fast - ref).abs().max().item<double>(), 1e-5);
    const torch::Tensor g_fast = torch::autograd::grad({fast.sum()}, {logits})[0];
    const torch::Tensor g_ref = torch::autograd::grad({ref.sum()}, {logits})[0];
    EXPECT_LT((g_fast - g_ref).abs().max().item<double>(), 1e-3);
}

TEST(WeightedSVD, TooLittleSupportIsAnInvalidSetNotAnError) {
    const KnownSet s = known_set(30, 10);
    BackboneOutput out;
    out.logits = torch::full({1, 30}, -1.0f);
    out.logits[0][0] = 1.0f;
    out.logits[0][1] = 1.0f;  // 2 < min_support 3
    solve_weighted_svd(s.input, WeightedSVDOptions(), &out);
    ASSERT_EQ(out.status.size(), 1u);
    EXPECT_FALSE(out.status[0].valid);
    EXPECT_THAT(out.status[0].reason, HasSubstr("only 2 correspondences"));
    EXPECT_TRUE(torch::equal(out.T_tgt_src[0], torch::eye(4)));
    EXPECT_FALSE(out.inlier_mask.any().item<bool>());

    WeightedSVDOptions bad;
    bad.min_support = 2;
    EXPECT_THROW(solve_weighted_svd(s.input, bad, &out), InvalidArgument);
}

TEST(PointCN, InferSolvesEachSetOfABatch) {
    PointCN model(PointCNOptions().num_layers(1).num_channels(8));
    model->eval();
    torch::NoGradGuard no_grad;
    const BackboneInput in = pointcn_input(2, 40, 4);
    const BackboneOutput out = model->infer(in);
    EXPECT_EQ(out.T_tgt_src.sizes(), (std::vector<int64_t>{2, 4, 4}));
    EXPECT_EQ(out.inlier_mask.sizes(), (std::vector<int64_t>{2, 40}));
    ASSERT_EQ(out.status.size(), 2u);
    for (int64_t b = 0; b < 2; ++b) {
        if (!out.status[static_cast<size_t>(b)].valid) continue;
        const torch::Tensor R = out.T_tgt_src[b].narrow(0, 0, 3).narrow(1, 0, 3);
        EXPECT_LT((R.matmul(R.t()) - torch::eye(3)).abs().max().item<double>(), 1e-5);
        EXPECT_NEAR(torch::det(R).item<double>(), 1.0, 1e-5);
    }
}

}  // namespace
}  // namespace gmf::models
