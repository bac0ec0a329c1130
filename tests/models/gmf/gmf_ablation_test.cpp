// SPDX-License-Identifier: MIT
// The paper's GMF ablations as configuration switches (issue 4 item 5), on every backbone:
// without Fusion-1 the model has no Fusion-1 layer and ignores the source image (F_i is the target
// image's tokens); without LCPE the Fusion-2 layers have no positional convolution; an ablation
// without GMF is refused rather than silently training the plain model.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <string>

#include "gmf/core/error.hpp"
#include "gmf/models/backbone.hpp"
#include "gmf/models/state_dict.hpp"
#include "models/small_backbone_config.hpp"

namespace gmf::models {
namespace {

using ::testing::HasSubstr;

BackboneInput ablation_input(uint64_t seed) {
    torch::manual_seed(seed);
    const torch::Tensor src = torch::rand({2, 96, 3}) * 2;
    BackboneInput in = BackboneInput::from_points(src, src + 0.3 + 0.01 * torch::randn({2, 96, 3}));
    in.src_image = torch::rand({2, 3, 48, 64});
    in.tgt_image = torch::rand({2, 3, 48, 64});
    return in;
}

BackboneConfig ablation_config() { return test::small_backbone_config(2, 16, true); }

std::size_t ablation_keys_with(const torch::nn::Module& m, const std::string& part) {
    std::size_t n = 0;
    for (const auto& [key, t] : state_dict(m)) n += key.find(part) != std::string::npos;
    return n;
}

// Fusion-1's module name in each backbone: DGR keeps its reference's name.
std::string ablation_fusion1_name(const std::string& model) {
    return model == "dgr" ? "image_fusion." : "fusion_layer_1.";
}

TEST(GMFAblation, WithoutFusion1TheSourceImageIsUnused) {
    for (const std::string model : {"pointdsc", "pointcn", "3dregnet", "dgr"}) {
        BackboneConfig c = ablation_config();
        torch::manual_seed(3);
        auto full = make_backbone(model, c);
        c.gmf_fusion1 = false;
        torch::manual_seed(3);
        auto ablated = make_backbone(model, c);
        EXPECT_GT(ablation_keys_with(full->module(), ablation_fusion1_name(model)), 0u) << model;
        EXPECT_EQ(ablation_keys_with(ablated->module(), ablation_fusion1_name(model)), 0u) << model;
        ablated->module().eval();
        torch::NoGradGuard no_grad;
        BackboneInput in = ablation_input(5);
        const torch::Tensor a = ablated->forward(in).logits;
        in.src_image = torch::rand_like(in.src_image);  // another source view: no effect
        EXPECT_TRUE(torch::equal(ablated->forward(in).logits, a)) << model;
        // Another target view: other logits. A flat grey one, as two noise images look alike to
        // untrained (near-uniform) attention.
        in.tgt_image = torch::full_like(in.tgt_image, 0.5);
        // (Exact comparison: the forward is deterministic, so any change is the image's. DGR's
        // untrained decoder passes the bottleneck's change on only at the 1e-7 level.)
        EXPECT_FALSE(torch::equal(ablated->forward(in).logits, a)) << model;
    }
}

TEST(GMFAblation, WithoutLCPETheFusion2LayersHaveNoPositionalConvolution) {
    for (const std::string model : {"pointdsc", "pointcn", "3dregnet", "dgr"}) {
        BackboneConfig c = ablation_config();
        auto full = make_backbone(model, c);
        c.gmf_lcpe = false;
        auto ablated = make_backbone(model, c);
        // LCPE lives in the Fusion-2 layers only (Fusion-1 has none, spec §3): two depthwise
        // convolutions (queries, context) of weight + bias each per Fusion-2.
        const std::size_t fusion2 = model == "dgr" ? 1 : 2;  // DGR: the bottleneck; else per block
        EXPECT_EQ(ablation_keys_with(full->module(), "cpe."), 4 * fusion2) << model;
        EXPECT_EQ(ablation_keys_with(ablated->module(), "cpe."), 0u) << model;
        ablated->module().eval();
        torch::NoGradGuard no_grad;
        const torch::Tensor logits = ablated->forward(ablation_input(7)).logits;
        EXPECT_TRUE(torch::isfinite(logits).all().item<bool>()) << model;
    }
}

TEST(GMFAblation, AnAblationWithoutGMFIsRefused) {
    BackboneConfig c;
    c.gmf_fusion1 = false;
    try {
        make_backbone("pointdsc", c);
        FAIL() << "no error";
    } catch (const InvalidArgument& e) {
        EXPECT_THAT(e.what(), HasSubstr("BackboneConfig.gmf_fusion1"));
        EXPECT_THAT(e.what(), HasSubstr("needs gmf on"));
    }
    c.gmf_fusion1 = true;
    c.gmf_lcpe = false;
    EXPECT_THROW(make_backbone("pointcn", c), InvalidArgument);
}

}  // namespace
}  // namespace gmf::models
