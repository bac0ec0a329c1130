// SPDX-License-Identifier: MIT
// The paper's concatenation baselines (models/texture_concat.hpp): the 12-d [x y z r g b] input
// whose colours are the pixels the end points project to, the sampled-ResNet-features variant
// after layer0, for PointDSC and PointCN; gradients reach the new inputs; the default builds the
// same network as before; bad configurations and missing pixels are errors.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <map>
#include <string>
#include <vector>

#include "gmf/core/error.hpp"
#include "gmf/models/backbone.hpp"
#include "gmf/models/backbones/pointcn.hpp"
#include "gmf/models/backbones/pointdsc.hpp"
#include "gmf/models/gmf/image_preprocessing.hpp"
#include "gmf/models/pixel_projection.hpp"
#include "gmf/models/state_dict.hpp"

namespace gmf::models {
namespace {

using ::testing::HasSubstr;

// A 16×12 view whose pixel (x, y) has colour (10x, 20y, 7), K with f = 10 at the centre.
ColorImage texcat_image() {
    ColorImage im;
    im.width = 16;
    im.height = 12;
    im.data.resize(16 * 12 * 3);
    for (int y = 0; y < 12; ++y) {
        for (int x = 0; x < 16; ++x) {
            im.at(x, y)[0] = static_cast<std::uint8_t>(10 * x);
            im.at(x, y)[1] = static_cast<std::uint8_t>(20 * y);
            im.at(x, y)[2] = 7;
        }
    }
    return im;
}

ViewCamera texcat_camera() {
    ViewCamera c;
    c.K.width = 16;
    c.K.height = 12;
    c.K.fx = c.K.fy = 10;
    c.K.cx = 7.5;
    c.K.cy = 5.5;
    return c;
}

// N points in front of the camera, a few behind; tgt = src + 0.2 m (same camera).
BackboneInput texcat_input(int64_t b, int64_t n, uint64_t seed) {
    torch::manual_seed(seed);
    torch::Tensor src = torch::rand({b, n, 3}) - 0.5;
    src.select(2, 2).add_(2.0);
    const torch::Tensor tgt = src + 0.2;
    src[0][0][2] = -1.0;  // behind the source camera (its target end point is seen)
    BackboneInput in = BackboneInput::from_points(src, tgt);
    ImagePreprocessing pre;
    pre.width = 16;
    pre.height = 12;  // no resize: the test reads pixels back exactly
    const torch::Tensor im = image_tensor(texcat_image(), pre);
    in.src_image = im.unsqueeze(0).repeat({b, 1, 1, 1});
    in.tgt_image = in.src_image.clone();
    std::vector<torch::Tensor> ps, pt;
    for (int64_t k = 0; k < b; ++k) {
        ps.push_back(project_to_grid(src[k], texcat_camera()));
        pt.push_back(project_to_grid(tgt[k], texcat_camera()));
    }
    in.src_pixels = torch::stack(ps);
    in.tgt_pixels = torch::stack(pt);
    return in;
}

std::map<std::string, torch::Tensor> texcat_keys(const torch::nn::Module& m) {
    std::map<std::string, torch::Tensor> out;
    for (const auto& [key, t] : state_dict(m)) out[key] = t;
    return out;
}

BackboneConfig texcat_config(const std::string& mode) {
    const auto parsed = texture_concat_from_name(mode);
    EXPECT_TRUE(parsed) << mode;
    BackboneConfig c;
    c.num_layers = 2;
    c.num_channels = 16;
    c.texture_concat = parsed.value_or(TextureConcat::kNone);
    return c;
}

TEST(TextureConcat, RgbInputIsCentredXyzAndThePixelsColour) {
    BackboneInput in = texcat_input(1, 20, 1);
    // One end point exactly on pixel (5, 3): u = 10·x/z + 7.5 = 5 at x = −0.5, z = 2.
    in.src[0][1] = torch::tensor({-0.5f, -0.5f, 2.0f});
    in.src_pixels[0][1] = project_to_grid(in.src[0][1].view({1, 3}), texcat_camera())[0];
    const torch::Tensor x = texture_corr(in, TextureConcat::kRgb);
    ASSERT_EQ(x.sizes(), (std::vector<int64_t>{1, 20, 12}));
    EXPECT_TRUE(torch::equal(x.narrow(2, 0, 3), in.corr.narrow(2, 0, 3)));
    EXPECT_TRUE(torch::equal(x.narrow(2, 6, 3), in.corr.narrow(2, 3, 3)));
    EXPECT_FLOAT_EQ(x[0][1][3].item<float>(), 50.0f / 255);  // r = 10·5
    EXPECT_FLOAT_EQ(x[0][1][4].item<float>(), 60.0f / 255);  // g = 20·3
    EXPECT_FLOAT_EQ(x[0][1][5].item<float>(), 7.0f / 255);
    // The point behind the camera reads black on its side only.
    EXPECT_EQ(x[0][0].narrow(0, 3, 3).abs().sum().item<float>(), 0.0f);
    EXPECT_GT(x[0][0].narrow(0, 9, 3).abs().sum().item<float>(), 0.0f);
    // Every colour is in [0, 1].
    EXPECT_GE(x.narrow(2, 3, 3).min().item<float>(), 0.0f);
    EXPECT_LE(x.narrow(2, 3, 3).max().item<float>(), 1.0f);
    EXPECT_TRUE(torch::equal(texture_corr(in, TextureConcat::kNone), in.corr));
}

TEST(TextureConcat, RgbWidensLayer0AndTrainsThroughTheColours) {
    for (const std::string model : {"pointdsc", "pointcn"}) {
        torch::manual_seed(2);
        auto net = make_backbone(model, texcat_config("rgb"));
        const auto sd = texcat_keys(net->module());
        const std::string layer0 = model == "pointdsc" ? "encoder.layer0.weight" : "layer0.weight";
        ASSERT_TRUE(sd.count(layer0)) << model;
        EXPECT_EQ(sd.at(layer0).sizes(), (std::vector<int64_t>{16, 12, 1})) << model;
        BackboneInput in = texcat_input(2, 32, 3);
        const BackboneOutput out = net->forward(in);
        EXPECT_EQ(out.logits.sizes(), (std::vector<int64_t>{2, 32})) << model;
        out.logits.sum().backward();
        torch::Tensor w;
        for (const auto& p : net->module().named_parameters()) {
            if (p.key() == layer0) w = p.value();
        }
        ASSERT_TRUE(w.defined());
        EXPECT_GT(w.grad().narrow(1, 3, 3).abs().sum().item<float>(), 0.0f) << model;  // src rgb
        EXPECT_GT(w.grad().narrow(1, 9, 3).abs().sum().item<float>(), 0.0f) << model;  // tgt rgb
        // A colour the model sees changes its output.
        torch::NoGradGuard no_grad;
        net->module().eval();
        const torch::Tensor a = net->forward(in).logits;
        in.src_image = 1.0 - in.src_image;
        EXPECT_GT((net->forward(in).logits - a).abs().max().item<float>(), 1e-6) << model;
    }
}

TEST(TextureConcat, FeaturesAreSampledAfterLayer0AndTrainTheEncoder) {
    for (const std::string model : {"pointdsc", "pointcn"}) {
        torch::manual_seed(4);
        auto net = make_backbone(model, texcat_config("features"));
        const std::string prefix = model == "pointdsc" ? "encoder.texture." : "texture.";
        const auto sd = texcat_keys(net->module());
        ASSERT_TRUE(sd.count(prefix + "proj.weight")) << model;
        EXPECT_EQ(sd.at(prefix + "proj.weight").sizes(), (std::vector<int64_t>{16, 16 + 256, 1}));
        EXPECT_TRUE(sd.count(prefix + "image_encoder.backbone.layer2.3.bn2.weight")) << model;
        const std::string layer0 = model == "pointdsc" ? "encoder.layer0.weight" : "layer0.weight";
        EXPECT_EQ(sd.at(layer0).sizes(), (std::vector<int64_t>{16, 6, 1})) << model;
        BackboneInput in = texcat_input(2, 24, 5);
        in.src_image = torch::rand({2, 3, 48, 64});  // any size: the pixels are normalised
        in.tgt_image = torch::rand({2, 3, 48, 64});
        net->forward(in).logits.sum().backward();
        for (const auto& p : net->module().named_parameters()) {
            if (p.key() == prefix + "image_encoder.backbone.conv1.weight" ||
                p.key() == prefix + "proj.weight") {
                EXPECT_GT(p.value().grad().abs().sum().item<float>(), 0.0f) << model << p.key();
            }
        }
    }
}

TEST(TextureConcat, NoneBuildsThePlainBackboneBitForBit) {
    BackboneInput in = texcat_input(2, 40, 6);
    for (const std::string model : {"pointdsc", "pointcn"}) {
        torch::manual_seed(7);
        auto a = make_backbone(model, texcat_config("none"));
        torch::manual_seed(7);
        std::shared_ptr<Backbone> b;
        if (model == "pointdsc") {
            b = std::make_shared<PointDSCImpl>(PointDSCOptions().num_layers(2).num_channels(16));
        } else {
            b = std::make_shared<PointCNImpl>(PointCNOptions().num_layers(2).num_channels(16));
        }
        EXPECT_EQ(state_dict(a->module()).size(), state_dict(b->module()).size()) << model;
        a->module().eval();
        b->module().eval();
        torch::NoGradGuard no_grad;
        // The pixels and images are ignored by the plain model.
        BackboneInput plain = BackboneInput::from_points(in.src, in.tgt);
        EXPECT_TRUE(torch::equal(a->forward(in).logits, b->forward(plain).logits)) << model;
    }
}

TEST(TextureConcat, ConfigurationsAndInputsAreChecked) {
    BackboneConfig c = texcat_config("rgb");
    c.gmf = true;
    EXPECT_THROW(c.validate(), InvalidArgument);
    EXPECT_THROW(make_backbone("3dregnet", texcat_config("rgb")), InvalidArgument);
    // Any name but the three is no baseline.
    EXPECT_FALSE(texture_concat_from_name("colour"));
    EXPECT_EQ(name_of(TextureConcat::kFeatures), "features");
    auto net = make_backbone("pointdsc", texcat_config("rgb"));
    BackboneInput in = texcat_input(1, 16, 8);
    in.tgt_pixels = torch::Tensor();
    try {
        net->forward(in);
        FAIL() << "no error";
    } catch (const InvalidArgument& e) {
        EXPECT_THAT(e.what(), HasSubstr("tgt_pixels"));
    }
    in = texcat_input(1, 16, 8);
    in.src_image = torch::Tensor();
    EXPECT_THROW(net->forward(in), InvalidArgument);
    EXPECT_TRUE(texcat_config("rgb").needs_pixels());
    EXPECT_TRUE(texcat_config("features").needs_images());
    EXPECT_FALSE(texcat_config("none").needs_images());
}

}  // namespace
}  // namespace gmf::models
