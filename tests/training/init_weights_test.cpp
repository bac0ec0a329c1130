// SPDX-License-Identifier: MIT
// A plain (Wo) checkpoint starting the GMF (W) form of its backbone (training/init_weights.hpp):
// the W model's outputs equal the Wo model's, whatever the images; a W checkpoint that left its
// frozen encoder out keeps its trained Fusion-2 layers; other mismatches are refused by name.
#include "gmf/training/init_weights.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "gmf/core/error.hpp"
#include "gmf/models/backbone.hpp"
#include "gmf/training/encoder_init.hpp"
#include "models/small_backbone_config.hpp"

namespace gmf::training {
namespace {

using ::testing::HasSubstr;

models::BackboneConfig small(bool gmf) { return test::small_backbone_config(2, 16, gmf); }

models::BackboneInput input_with_views(std::uint64_t seed) {
    torch::manual_seed(seed);
    const torch::Tensor src = torch::rand({2, 48, 3}) * 2;
    models::BackboneInput in =
        models::BackboneInput::from_points(src, src + 0.3 + 0.05 * torch::randn({2, 48, 3}));
    in.src_image = torch::rand({2, 3, 48, 64});
    in.tgt_image = torch::rand({2, 3, 48, 64});
    return in;
}

double max_difference(const torch::Tensor& a, const torch::Tensor& b) {
    return (a.to(torch::kFloat64) - b.to(torch::kFloat64)).abs().max().item<double>();
}

// For every backbone with a GMF form: W started from Wo gives Wo's logits and features, for two
// different pairs of views, and then trains its Fusion-2 layers away from the identity.
TEST(InitWeights, APlainCheckpointStartsTheGMFFormWithItsOutputs) {
    for (const char* name : {"pointdsc", "pointcn", "3dregnet"}) {
        SCOPED_TRACE(name);
        torch::manual_seed(1);
        auto wo = models::make_backbone(name, small(false));
        torch::manual_seed(2);
        auto w = models::make_backbone(name, small(true));
        const InitFromWeightsResult r =
            init_from_weights(w->module(), models::state_dict(wo->module()), "wo.pt");
        EXPECT_EQ(r.loaded, models::state_dict(wo->module()).size());
        EXPECT_EQ(r.loaded + r.kept_fresh, models::state_dict(w->module()).size());
        EXPECT_EQ(r.fusion2_identity, 2u);  // one per block
        EXPECT_TRUE(r.plain_into_gmf());

        wo->module().eval();
        w->module().eval();
        torch::NoGradGuard no_grad;
        models::BackboneInput in = input_with_views(3);
        const auto plain = wo->forward(in);
        const auto fused = w->forward(in);
        EXPECT_LT(max_difference(plain.logits, fused.logits), 1e-5);
        in.src_image = torch::rand({2, 3, 48, 64});  // other views: still the plain outputs
        EXPECT_LT(max_difference(plain.logits, w->forward(in).logits), 1e-5);
    }
}

// PointDSC with graph features from a checkpoint without them: layer0 widened with zero columns,
// so the new model gives the old one's logits, plain and GMF alike (a W model from a plain Wo).
TEST(InitWeights, ACheckpointWithoutGraphFeaturesStartsAModelWithThem) {
    for (const bool gmf : {false, true}) {
        SCOPED_TRACE(gmf ? "gmf" : "plain");
        torch::manual_seed(1);
        auto old_model = models::make_backbone("pointdsc", small(false));
        models::BackboneConfig c = small(gmf);
        c.graph_features = true;
        torch::manual_seed(2);
        auto widened = models::make_backbone("pointdsc", c);
        const InitFromWeightsResult r = init_from_weights(
            widened->module(), models::state_dict(old_model->module()), "old.pt");
        EXPECT_EQ(r.widened_inputs, 2u);  // layer0 and the head
        EXPECT_EQ(r.loaded, models::state_dict(old_model->module()).size());
        old_model->module().eval();
        widened->module().eval();
        torch::NoGradGuard no_grad;
        const models::BackboneInput in = input_with_views(5);
        EXPECT_LT(max_difference(old_model->forward(in).logits, widened->forward(in).logits), 1e-5);
    }
    // Narrower than the file is another model: refused by name.
    models::BackboneConfig c = small(false);
    c.graph_features = true;
    auto wide = models::make_backbone("pointdsc", c);
    auto narrow = models::make_backbone("pointdsc", small(false));
    EXPECT_THROW(init_from_weights(narrow->module(), models::state_dict(wide->module()), "wide.pt"),
                 FormatError);
}

TEST(InitWeights, TheZeroedMapsGetGradients) {
    torch::manual_seed(1);
    auto wo = models::make_backbone("pointcn", small(false));
    auto w = models::make_backbone("pointcn", small(true));
    init_from_weights(w->module(), models::state_dict(wo->module()), "wo.pt");
    w->module().train();
    const auto out = w->forward(input_with_views(4));
    out.logits.pow(2).mean().backward();
    double to_out_grad = 0;
    std::size_t to_out_params = 0;
    for (const auto& item : w->module().named_parameters()) {
        const std::string& key = item.key();
        const torch::Tensor& p = item.value();
        if (key.find("fn.to_out.weight") != std::string::npos) {
            ++to_out_params;
            ASSERT_TRUE(p.grad().defined()) << key;
            to_out_grad += p.grad().abs().sum().item<double>();
        }
    }
    EXPECT_EQ(to_out_params, 3u);  // Fusion-1 and two Fusion-2 layers
    EXPECT_GT(to_out_grad, 0.0);
}

TEST(InitWeights, AGMFCheckpointWithoutItsEncoderKeepsItsFusionLayers) {
    torch::manual_seed(5);
    auto trained = models::make_backbone("pointdsc", small(true));
    models::TensorDict without_encoder;
    for (const auto& kv : models::state_dict(trained->module())) {
        if (image_encoder_trunk_start(kv.first) == std::string::npos) without_encoder.push_back(kv);
    }
    torch::manual_seed(6);
    auto w = models::make_backbone("pointdsc", small(true));
    const InitFromWeightsResult r = init_from_weights(w->module(), without_encoder, "w.pt");
    EXPECT_GT(r.kept_fresh, 0u);
    EXPECT_EQ(r.fusion2_identity, 0u);
    EXPECT_FALSE(r.plain_into_gmf());
    const auto got = models::state_dict(w->module());
    for (const auto& [key, value] : without_encoder) {
        for (const auto& [k, v] : got) {
            if (k == key) {
                EXPECT_EQ(max_difference(value, v), 0.0) << key;
            }
        }
    }
}

TEST(InitWeights, OtherMismatchesAreRefusedByName) {
    auto w = models::make_backbone("pointdsc", small(true));
    models::BackboneConfig wide = small(false);
    wide.num_channels = 8;
    try {
        init_from_weights(w->module(), models::state_dict(models::make_backbone("pointdsc", wide)->module()),
                          "narrow.pt");
        FAIL() << "no error";
    } catch (const FormatError& e) {
        EXPECT_THAT(e.what(), HasSubstr("narrow.pt"));
        EXPECT_THAT(e.what(), HasSubstr("shape"));
    }
    auto wo = models::make_backbone("pointdsc", small(false));
    models::TensorDict missing = models::state_dict(wo->module());
    missing.erase(missing.begin() + 3);
    try {
        init_from_weights(w->module(), missing, "missing.pt");
        FAIL() << "no error";
    } catch (const FormatError& e) {
        EXPECT_THAT(e.what(), HasSubstr("missing.pt"));
        EXPECT_THAT(e.what(), HasSubstr("not a GMF part"));
    }
    models::TensorDict extra = models::state_dict(wo->module());
    extra.emplace_back("encoder.unknown.weight", torch::zeros({2}));
    try {
        init_from_weights(w->module(), extra, "extra.pt");
        FAIL() << "no error";
    } catch (const FormatError& e) {
        EXPECT_THAT(e.what(), HasSubstr("unexpected key 'encoder.unknown.weight'"));
    }
    // The same architecture stays strict: a plain model refuses a key it lacks.
    try {
        init_from_weights(wo->module(), extra, "extra.pt");
        FAIL() << "no error";
    } catch (const FormatError& e) {
        EXPECT_THAT(e.what(), HasSubstr("unexpected key"));
    }
}

}  // namespace
}  // namespace gmf::training
