// SPDX-License-Identifier: MIT
// β's degree and eigenvector channels (models/nn/graph_features.hpp) and PointDSC with them.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cstdint>
#include <vector>

#include "gmf/core/error.hpp"
#include "gmf/evaluation/metrics.hpp"
#include "gmf/models/backbones/pointdsc.hpp"
#include "gmf/models/nn/geometry.hpp"
#include "gmf/models/nn/graph_features.hpp"
#include "gmf/models/nn/sparse_attention_function.hpp"
#include "models/cube_correspondences.hpp"

namespace gmf::models {
namespace {

using GraphSet = test_sets::CubeCorrespondences;
constexpr auto graph_set = test_sets::cube_correspondences;

torch::Tensor graph_beta(const GraphSet& s) {
    return spatial_compatibility(pairwise_distance(s.src), pairwise_distance(s.tgt),
                                 torch::full({1}, 0.1f));
}

double graph_auc(const torch::Tensor& score, const torch::Tensor& labels) {  // one set, [N]
    const torch::Tensor s = score.to(torch::kFloat64).contiguous();
    const torch::Tensor l = labels.to(torch::kUInt8).contiguous();
    return evaluation::ranking_auc({s.data_ptr<double>(), s.data_ptr<double>() + s.numel()},
                                   {l.data_ptr<uint8_t>(), l.data_ptr<uint8_t>() + l.numel()});
}

TEST(GraphFeatures, SparseEqualsDense) {
    const GraphSet s = graph_set(3, 400, 0.08, 11);
    const torch::Tensor dense = graph_features(graph_beta(s));
    const torch::Tensor sparse = graph_features(
        SparseCompatibility::from_points(s.src, s.tgt, torch::full({1}, 0.1f)));
    ASSERT_EQ(dense.sizes(), (std::vector<int64_t>{3, 400, kGraphFeatureChannels}));
    ASSERT_EQ(sparse.sizes(), dense.sizes());
    EXPECT_LT((dense - sparse).abs().max().item<double>(), 1e-4 * GraphFeatureOptions().gain);
    // Standardised per set and channel, then at the gain.
    const double gain = GraphFeatureOptions().gain;
    EXPECT_LT(dense.mean(1).abs().max().item<double>(), 1e-5 * gain);
    EXPECT_NEAR(dense.std(1, false).min().item<double>(), gain, 1e-4 * gain);
    EXPECT_NEAR(dense.std(1, false).max().item<double>(), gain, 1e-4 * gain);
}

TEST(GraphFeatures, RankTheInliersOfLowInlierSets) {
    // 5 % inliers of 1,000: the FPFH regime in which PointDSC's own classifier stayed near chance.
    const GraphSet s = graph_set(2, 1000, 0.05, 12);
    const torch::Tensor g = graph_features(graph_beta(s));
    for (int64_t b = 0; b < 2; ++b) {
        EXPECT_GT(graph_auc(g[b].select(1, 0), s.labels[b]), 0.95) << "degree, set " << b;
        EXPECT_GT(graph_auc(g[b].select(1, 1), s.labels[b]), 0.95) << "eigenvector, set " << b;
    }
}

TEST(GraphFeatures, InvariantToARigidMotionOfTheSource) {
    const GraphSet s = graph_set(1, 300, 0.1, 13);
    torch::manual_seed(14);
    const torch::Tensor R = std::get<0>(torch::linalg::qr(torch::randn({3, 3})));
    const torch::Tensor moved = s.src.matmul(R.t()) + torch::tensor({5.0f, -2.0f, 1.0f});
    const torch::Tensor sigma = torch::full({1}, 0.1f);
    const torch::Tensor a = graph_features(SparseCompatibility::from_points(s.src, s.tgt, sigma));
    const torch::Tensor b = graph_features(SparseCompatibility::from_points(moved, s.tgt, sigma));
    EXPECT_LT((a - b).abs().max().item<double>(), 1e-3 * GraphFeatureOptions().gain);
}

TEST(GraphFeatures, AConstantChannelIsZero) {
    // No pair compatible (every target 10 m further along x per index): degree and eigenvector
    // are constant 0, so both channels are 0 rather than NaN.
    const torch::Tensor src = torch::rand({1, 50, 3});
    const torch::Tensor tgt = torch::arange(50, torch::kFloat32).reshape({1, 50, 1}) *
                              torch::tensor({10.0f, 0.0f, 0.0f});
    const torch::Tensor g =
        graph_features(SparseCompatibility::from_points(src, tgt, torch::full({1}, 0.1f)));
    EXPECT_EQ(g.abs().max().item<double>(), 0.0);
    const torch::Tensor one = graph_features(torch::ones({2, 1, 1}));
    EXPECT_EQ(one.abs().max().item<double>(), 0.0);
    EXPECT_THROW(graph_features(torch::ones({2, 3})), InvalidArgument);
    GraphFeatureOptions bad;
    bad.power_iterations = 0;
    EXPECT_THROW(graph_features(torch::ones({1, 2, 2}), bad), InvalidArgument);
    bad = GraphFeatureOptions();
    bad.gain = 0;
    EXPECT_THROW(graph_features(torch::ones({1, 2, 2}), bad), InvalidArgument);
}

TEST(GraphFeatures, PointDSCGivesTheSameLogitsDenseSparseAndTiled) {
    const GraphSet s = graph_set(2, 300, 0.1, 15);
    const BackboneInput in = BackboneInput::from_points(s.src, s.tgt);
    torch::manual_seed(16);
    PointDSC dense(PointDSCOptions().num_layers(3).graph_features(true).evaluation(
        PointDSCEvaluation::kDense));
    EXPECT_EQ(dense->encoder->layer0->weight.size(1), 6 + kGraphFeatureChannels);
    EXPECT_EQ(dense->classification->ptr(0)->as<torch::nn::Conv1d>()->weight.size(1),
              128 + kGraphFeatureChannels);
    PointDSC automatic(PointDSCOptions().num_layers(3).graph_features(true));
    torch::NoGradGuard no_grad;
    for (const auto& p : dense->named_parameters()) {
        automatic->named_parameters()[p.key()].copy_(p.value());
    }
    for (const auto& b : dense->named_buffers()) automatic->named_buffers()[b.key()].copy_(b.value());
    dense->eval();
    automatic->eval();
    const torch::Tensor reference = dense->forward(in).logits;
    ASSERT_TRUE(automatic->uses_tiled(in));
    const torch::Tensor tiled = automatic->infer(in).logits;
    EXPECT_LT((tiled - reference).abs().max().item<double>(),
              1e-4 * reference.abs().max().item<double>());
    {
        torch::AutoGradMode grad(true);
        ASSERT_TRUE(automatic->uses_sparse_training(in));
        const torch::Tensor sparse = automatic->forward(in).logits;
        EXPECT_LT((sparse - reference).abs().max().item<double>(),
                  1e-4 * reference.abs().max().item<double>());
    }
    // The channels carry signal into the logits: without them (zeroed columns) they change.
    automatic->encoder->layer0->weight.narrow(1, 6, kGraphFeatureChannels).zero_();
    EXPECT_GT((automatic->infer(in).logits - tiled).abs().max().item<double>(), 1e-3);
}

TEST(GraphFeatures, OnlyPointDSCTakesThem) {
    BackboneConfig c;
    c.graph_features = true;
    EXPECT_THROW(make_backbone("pointcn", c), InvalidArgument);
    EXPECT_NO_THROW(make_backbone("pointdsc", c));
}

}  // namespace
}  // namespace gmf::models
