// SPDX-License-Identifier: MIT
// The image encoder started from given weights and frozen (training/encoder_init.hpp): from a
// torchvision-named dict and from another gmf model, strict about keys, and a clear error for a
// model without an encoder.
#include "gmf/training/encoder_init.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "gmf/core/error.hpp"
#include "gmf/models/backbone.hpp"
#include "gmf/training/checkpoint.hpp"
#include "models/small_backbone_config.hpp"
#include "test_data.hpp"

namespace gmf::training {
namespace {

using ::testing::HasSubstr;

models::BackboneConfig small_gmf() { return test::small_backbone_config(2, 16, true); }

// Max |a − b| over the trunk of the first encoder of two models.
double trunk_difference(torch::nn::Module& a, torch::nn::Module& b) {
    const auto ta = models::state_dict(*find_image_encoders(a).at(0)->backbone);
    const auto tb = models::state_dict(*find_image_encoders(b).at(0)->backbone);
    EXPECT_EQ(ta.size(), tb.size());
    double d = 0;
    for (std::size_t k = 0; k < ta.size(); ++k) {
        EXPECT_EQ(ta[k].first, tb[k].first);
        d = std::max(d, (ta[k].second.to(torch::kFloat64) - tb[k].second.to(torch::kFloat64))
                            .abs()
                            .max()
                            .item<double>());
    }
    return d;
}

TEST(EncoderInit, FindsEveryBackbonesEncoder) {
    for (const char* name : {"pointdsc", "pointcn", "3dregnet"}) {
        auto gmf = models::make_backbone(name, small_gmf());
        EXPECT_EQ(find_image_encoders(gmf->module()).size(), 1u) << name;
        models::BackboneConfig plain = small_gmf();
        plain.gmf = false;
        auto off = models::make_backbone(name, plain);
        EXPECT_TRUE(find_image_encoders(off->module()).empty()) << name;
    }
}

TEST(EncoderInit, LoadsAnotherModelsEncoderOrATorchvisionDictAndFreezes) {
    const auto dir = test::scratch_dir();
    torch::manual_seed(1);
    auto source = models::make_backbone("pointdsc", small_gmf());
    torch::manual_seed(2);
    auto target = models::make_backbone("pointcn", small_gmf());
    ASSERT_GT(trunk_difference(source->module(), target->module()), 1e-3);

    // A gmf checkpoint of another backbone: its `image_encoder.backbone.` keys, prefix removed.
    write_checkpoint(dir / "source.pt", source->module(), nullptr, {{"model", "pointdsc"}});
    const models::TensorDict trunk = read_image_encoder_weights(dir / "source.pt");
    ASSERT_FALSE(trunk.empty());
    for (const auto& [key, t] : trunk) {
        EXPECT_EQ(key.find("image_encoder"), std::string::npos) << key;
    }
    EncoderInitOptions o;
    o.weights = dir / "source.pt";
    o.freeze = true;
    init_image_encoders(target->module(), o);
    EXPECT_EQ(trunk_difference(source->module(), target->module()), 0.0);
    auto* enc = find_image_encoders(target->module()).at(0);
    target->module().train();
    EXPECT_FALSE(enc->backbone->is_training());  // frozen BatchNorms keep their statistics
    std::size_t trainable_outside = 0;
    for (const auto& p : target->module().named_parameters()) {
        const bool in_encoder = p.key().find("image_encoder.") != std::string::npos;
        if (in_encoder) {
            EXPECT_FALSE(p.value().requires_grad()) << p.key();
        }
        trainable_outside += !in_encoder && p.value().requires_grad();
    }
    EXPECT_GT(trainable_outside, 0u);

    // A torchvision-named plain dict (what `torch.save(resnet34().state_dict())` converts to),
    // with a layer3 key that is ignored.
    models::TensorDict tv =
        models::state_dict(*find_image_encoders(source->module()).at(0)->backbone);
    tv.emplace_back("layer3.0.conv1.weight", torch::zeros({256, 128, 3, 3}));
    models::write_tensor_dict(dir / "resnet34.pt", tv);
    torch::manual_seed(3);
    auto third = models::make_backbone("3dregnet", small_gmf());
    init_image_encoders(third->module(), {dir / "resnet34.pt", false});
    EXPECT_EQ(trunk_difference(source->module(), third->module()), 0.0);
    EXPECT_TRUE(
        find_image_encoders(third->module()).at(0)->backbone->conv1->weight.requires_grad());

    // A trunk key missing: a FormatError naming the file and the key.
    tv.erase(tv.begin());
    models::write_tensor_dict(dir / "partial.pt", tv);
    try {
        init_image_encoders(third->module(), {dir / "partial.pt", false});
        FAIL() << "no error";
    } catch (const FormatError& e) {
        EXPECT_THAT(e.what(), HasSubstr("partial.pt"));
        EXPECT_THAT(e.what(), HasSubstr("conv1.weight"));
    }
}

TEST(EncoderInit, AModelWithoutAnEncoderIsAClearError) {
    models::BackboneConfig plain = small_gmf();
    plain.gmf = false;
    auto off = models::make_backbone("pointcn", plain);
    init_image_encoders(off->module(), {});  // nothing asked: nothing to do
    try {
        init_image_encoders(off->module(), {{}, true});
        FAIL() << "no error";
    } catch (const InvalidArgument& e) {
        EXPECT_THAT(e.what(), HasSubstr("--freeze-image-encoder"));
        EXPECT_THAT(e.what(), HasSubstr("no image encoder"));
    }
    EXPECT_THROW(read_image_encoder_weights("/nonexistent/resnet34.pt"), IoError);
}

}  // namespace
}  // namespace gmf::training
