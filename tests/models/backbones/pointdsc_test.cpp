// SPDX-License-Identifier: MIT
// The PointDSC backbone and the backbone interface on small inputs (no fixture; parity is in
// backbones/pointdsc_parity_test.cpp).
#include "gmf/models/backbones/pointdsc.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "gmf/core/error.hpp"
#include "gmf/models/backbone.hpp"

namespace gmf::models {
namespace {

using ::testing::HasSubstr;

BackboneInput small_input(int64_t n, uint64_t seed) {
    torch::manual_seed(seed);
    const torch::Tensor src = torch::rand({1, n, 3}) * 2;
    return BackboneInput::from_points(src, src + 0.3 + 0.01 * torch::randn({1, n, 3}));
}

TEST(FeatureSimilarity, MatchesTheFormulaAndTrainsSigma) {
    // Unit vectors at 0°, 60° and 90°, σ = 0.8: M_01 = 1 − (1 − cos 60°)/0.64 = 0.21875,
    // M_12 = 1 − (1 − cos 30°)/0.64, M_02 = 1 − 1/0.64 < 0, clamped to 0.
    const float c30 = std::sqrt(3.0f) / 2;
    const torch::Tensor f = torch::tensor({1.0f, 0.0f, 0.5f, c30, 0.0f, 1.0f}).view({1, 3, 2});
    const torch::Tensor sigma = torch::full({1}, 0.8f, torch::requires_grad());
    const torch::Tensor M = feature_similarity(f, sigma);
    EXPECT_NEAR(M[0][0][1].item<float>(), 0.21875f, 1e-6);
    EXPECT_NEAR(M[0][1][2].item<float>(), 1 - (1 - c30) / 0.64f, 1e-6);
    EXPECT_EQ(M[0][0][2].item<float>(), 0.0f);
    for (int i = 0; i < 3; ++i) EXPECT_EQ(M[0][i][i].item<float>(), 0.0f);
    EXPECT_TRUE(torch::allclose(M, M.transpose(1, 2)));

    M.sum().backward();
    // d/dσ of 1 − (1 − x)/σ² is 2(1 − x)/σ³, summed over the two unclamped pairs, both ways.
    const float expected = 2 * 2 * (0.5f + (1 - c30)) / (0.8f * 0.8f * 0.8f);
    EXPECT_NEAR(sigma.grad().item<float>(), expected, 1e-4);
}

TEST(PointDSC, TrainingForwardAlsoGivesTheSimilarityMatrix) {
    PointDSC model(PointDSCOptions().num_layers(2).num_channels(16));
    const BackboneInput in = small_input(64, 1);
    model->train();
    const BackboneOutput train = model->forward(in);
    EXPECT_EQ(train.features.sizes(), (std::vector<int64_t>{1, 16, 64}));
    EXPECT_EQ(train.logits.sizes(), (std::vector<int64_t>{1, 64}));
    ASSERT_TRUE(train.similarity.defined());
    EXPECT_EQ(train.similarity.sizes(), (std::vector<int64_t>{1, 64, 64}));
    // Gradients reach the learnable σ through M and the network through the logits.
    (train.similarity.mean() + train.logits.mean()).backward();
    ASSERT_TRUE(model->sigma.grad().defined());
    EXPECT_NE(model->sigma.grad().item<float>(), 0.0f);
    EXPECT_TRUE(model->encoder->layer0->weight.grad().defined());
    EXPECT_FALSE(model->sigma_spat.requires_grad());  // σ_d is fixed, as in the reference

    model->eval();
    torch::NoGradGuard no_grad;
    EXPECT_FALSE(model->forward(in).similarity.defined());
}

TEST(PointDSC, InferGivesOneTransformAndMaskPerSet) {
    PointDSC model(PointDSCOptions().num_layers(2).num_channels(16));
    model->eval();
    const BackboneInput a = small_input(80, 2);
    const BackboneInput b = small_input(80, 3);
    BackboneInput both;
    both.src = torch::cat({a.src, b.src});
    both.tgt = torch::cat({a.tgt, b.tgt});
    both.corr = torch::cat({a.corr, b.corr});
    torch::NoGradGuard no_grad;
    const BackboneOutput out = model->infer(both);
    EXPECT_EQ(out.T_tgt_src.sizes(), (std::vector<int64_t>{2, 4, 4}));
    EXPECT_EQ(out.inlier_mask.sizes(), (std::vector<int64_t>{2, 80}));
    ASSERT_EQ(out.status.size(), 2u);
    // Each set is solved on its own: the batch gives what each set gives alone.
    const BackboneOutput alone = model->infer(b);
    EXPECT_TRUE(torch::allclose(out.T_tgt_src[1], alone.T_tgt_src[0], 1e-5, 1e-6));
    EXPECT_TRUE(torch::equal(out.inlier_mask[1], alone.inlier_mask[0]));
}

TEST(BackboneRegistry, MakesPointDSCFromTheDatasetConfig) {
    BackboneConfig config;
    config.num_layers = 3;
    config.sigma_d = 1.2;
    config.inlier_threshold = 0.6;
    const auto backbone = make_backbone("pointdsc", config);
    auto* pointdsc = dynamic_cast<PointDSCImpl*>(backbone.get());
    ASSERT_NE(pointdsc, nullptr);
    EXPECT_EQ(pointdsc->encoder->pointcn.size(), 3u);
    EXPECT_FLOAT_EQ(pointdsc->sigma_spat.item<float>(), 1.2f);
    EXPECT_DOUBLE_EQ(pointdsc->options.solver().inlier_threshold, 0.6);
    EXPECT_DOUBLE_EQ(pointdsc->options.solver().nms_radius, 0.6);
    EXPECT_THAT(backbone_names(), ::testing::Contains("pointdsc"));
}

TEST(BackboneRegistry, UnknownNamesAndBadConfigsAreNamed) {
    try {
        make_backbone("pointnet");
        FAIL() << "expected InvalidArgument";
    } catch (const InvalidArgument& e) {
        EXPECT_THAT(e.what(), HasSubstr("unknown backbone 'pointnet'"));
        EXPECT_THAT(e.what(), HasSubstr("pointdsc"));
    }
    BackboneConfig config;
    config.sigma_d = 0;
    EXPECT_THAT([&] { make_backbone("pointdsc", config); },
                ::testing::ThrowsMessage<InvalidArgument>(HasSubstr("BackboneConfig.sigma_d")));
}

TEST(BackboneInput, ValidationNamesTheField) {
    PointDSC model(PointDSCOptions().num_layers(1).num_channels(8));
    BackboneInput in = small_input(20, 4);
    in.tgt = in.tgt.narrow(1, 0, 19);
    EXPECT_THAT([&] { model->forward(in); },
                ::testing::ThrowsMessage<InvalidArgument>(HasSubstr("BackboneInput.tgt: shape")));
    in = small_input(20, 4);
    in.src[0][3][1] = std::nanf("");
    EXPECT_THAT([&] { model->forward(in); },
                ::testing::ThrowsMessage<InvalidArgument>(HasSubstr("contains NaN")));
}

}  // namespace
}  // namespace gmf::models
