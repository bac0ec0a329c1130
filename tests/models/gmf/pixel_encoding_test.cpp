// SPDX-License-Identifier: MIT
// The pixel encoding of Fusion-2's queries (models/gmf/pixel_encoding.hpp, issue 4 item 6b): its
// layout and values, zero for unseen end points, the `pixel_pe` Linear in every Fusion-2 (only
// when on: off builds the paper's keys and computes the same numbers), and that it is trained.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "gmf/core/error.hpp"
#include "gmf/models/backbone.hpp"
#include "gmf/models/gmf/pixel_encoding.hpp"
#include "gmf/models/pixel_projection.hpp"
#include "gmf/models/state_dict.hpp"
#include "models/small_backbone_config.hpp"

namespace gmf::models {
namespace {

using ::testing::HasSubstr;

TEST(PixelEncoding, LayoutAndValues) {
    EXPECT_EQ(pixel_encoding_dim(4), 34);
    const torch::Tensor s = torch::tensor({0.5f, -0.25f}).view({1, 1, 2});
    const torch::Tensor t = torch::full({1, 1, 2}, kPixelOutside);
    const torch::Tensor e = pixel_encoding(s, t, 2);
    ASSERT_EQ(e.sizes(), (std::vector<int64_t>{1, 1, 18}));
    // [v, sin(πx), sin(πy), cos(πx), cos(πy), sin(2πx), sin(2πy), cos(2πx), cos(2πy)] per view
    const float expect[9] = {1,
                             1,
                             static_cast<float>(std::sin(-M_PI / 4)),
                             static_cast<float>(std::cos(M_PI / 2)),
                             static_cast<float>(std::cos(-M_PI / 4)),
                             static_cast<float>(std::sin(M_PI)),
                             -1,
                             -1,
                             static_cast<float>(std::cos(-M_PI / 2))};
    for (int i = 0; i < 9; ++i) EXPECT_NEAR(e[0][0][i].item<float>(), expect[i], 1e-6) << i;
    EXPECT_EQ(e[0][0].narrow(0, 9, 9).abs().sum().item<float>(), 0.0f);  // the unseen target
    EXPECT_THROW(pixel_encoding(s, t, 0), InvalidArgument);
}

BackboneConfig pixpe_config(bool on) {
    BackboneConfig c = test::small_backbone_config(2, 16, true);
    c.gmf_pixel_pe = on;
    return c;
}

BackboneInput pixpe_input() {
    torch::manual_seed(21);
    const torch::Tensor src = torch::rand({2, 40, 3}) * 2;
    BackboneInput in = BackboneInput::from_points(src, src + 0.1);
    in.src_image = torch::rand({2, 3, 48, 64});
    in.tgt_image = torch::rand({2, 3, 48, 64});
    in.src_pixels = torch::rand({2, 40, 2}) * 2 - 1;
    in.tgt_pixels = torch::rand({2, 40, 2}) * 2 - 1;
    in.tgt_pixels[0][0].fill_(kPixelOutside);
    return in;
}

TEST(PixelEncoding, OffIsThePapersModelBitForBit) {
    for (const std::string model : {"pointdsc", "pointcn"}) {
        BackboneConfig plain = pixpe_config(false);
        torch::manual_seed(5);
        auto a = make_backbone(model, plain);
        torch::manual_seed(5);
        auto b = make_backbone(model, BackboneConfig(plain));
        EXPECT_EQ(state_dict(a->module()).size(), state_dict(b->module()).size());
        BackboneInput in = pixpe_input();
        a->module().eval();
        torch::NoGradGuard no_grad;
        const torch::Tensor with_pixels = a->forward(in).logits;
        in.src_pixels = in.tgt_pixels = torch::Tensor();
        EXPECT_TRUE(torch::equal(with_pixels, a->forward(in).logits)) << model;
    }
}

TEST(PixelEncoding, OnAddsOneLinearPerFusion2AndTrainsIt) {
    for (const std::string model : {"pointdsc", "pointcn"}) {
        torch::manual_seed(6);
        auto off = make_backbone(model, pixpe_config(false));
        torch::manual_seed(6);
        auto on = make_backbone(model, pixpe_config(true));
        const auto sd_off = state_dict(off->module());
        const auto sd_on = state_dict(on->module());
        EXPECT_EQ(sd_on.size(), sd_off.size() + 2 * 2) << model;  // weight + bias, 2 blocks
        std::size_t found = 0;
        for (const auto& [key, t] : sd_on) {
            if (key.find("pixel_pe.weight") != std::string::npos) {
                EXPECT_EQ(t.sizes(), (std::vector<int64_t>{16, 34})) << key;
                ++found;
            }
        }
        EXPECT_EQ(found, 2u) << model;
        BackboneInput in = pixpe_input();
        on->forward(in).logits.sum().backward();
        for (const auto& p : on->module().named_parameters()) {
            if (p.key().find("pixel_pe.weight") != std::string::npos) {
                EXPECT_GT(p.value().grad().abs().sum().item<float>(), 0.0f) << p.key();
            }
        }
        // The encoding changes the output; without pixels the model says what is missing.
        torch::NoGradGuard no_grad;
        on->module().eval();
        const torch::Tensor a = on->forward(in).logits;
        BackboneInput moved = in;
        moved.src_pixels = -in.src_pixels;
        EXPECT_GT((on->forward(moved).logits - a).abs().max().item<float>(), 1e-6) << model;
        moved.src_pixels = torch::Tensor();
        try {
            on->forward(moved);
            FAIL() << "no error";
        } catch (const InvalidArgument& e) {
            EXPECT_THAT(e.what(), HasSubstr("src_pixels"));
        }
    }
    BackboneConfig c = pixpe_config(true);
    c.gmf = false;
    EXPECT_THROW(c.validate(), InvalidArgument);
}

}  // namespace
}  // namespace gmf::models
