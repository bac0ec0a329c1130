// SPDX-License-Identifier: MIT
// GMF in the two PointCN-family backbones (spec §3–§4): `pointcn` (GMF's 3DRegNet) and `3dregnet`
// (the original), each with the image encoder, Fusion-1 and a Fusion-2 after every block. Checked:
// GMF off is the plain model; GMF on adds exactly the encoder, Fusion-1 and one Fusion-2 per block
// with the parameter counts worked out by hand; the images change the outputs and equal inputs
// give equal outputs; the BCE's gradient reaches the image encoder; missing images are errors
// naming the field; infer() and clone() work with GMF on.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <functional>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "gmf/core/error.hpp"
#include "gmf/models/backbone.hpp"
#include "gmf/models/backbones/pointcn.hpp"
#include "gmf/models/backbones/regnet3d.hpp"
#include "gmf/models/gmf/gmf.hpp"
#include "gmf/models/state_dict.hpp"
#include "models/cube_correspondences.hpp"

namespace gmf::models {
namespace {

using ::testing::HasSubstr;

// B sets of N correspondences (tgt a shifted, noisy copy of src) and two 64×48 images per set.
BackboneInput cngmf_input(int64_t b, int64_t n, uint64_t seed) {
    BackboneInput in = test_sets::shifted_copy_input(b, n, seed);
    in.src_image = torch::rand({b, 3, 48, 64});
    in.tgt_image = torch::rand({b, 3, 48, 64});
    return in;
}

int64_t cngmf_parameter_count(const torch::nn::Module& m) {
    int64_t n = 0;
    for (const auto& p : m.parameters()) n += p.numel();
    return n;
}

std::map<std::string, std::vector<int64_t>> cngmf_shapes(const torch::nn::Module& m) {
    std::map<std::string, std::vector<int64_t>> shapes;
    for (const auto& [key, t] : state_dict(m)) shapes[key] = t.sizes().vec();
    return shapes;
}

double cngmf_max_abs(const torch::Tensor& a, const torch::Tensor& b) {
    return (a - b).abs().max().item<double>();
}

// Hand count of one fusion layer's parameters (fusion_layer.hpp), queries of width cq, context of
// width cc = 128, head width d, GEGLU mult 4:
//   LCPE       proj_q 3cq + cq, proj_content 3cc + cc
//   attention  to_q d·cq, to_kv 2d·cc, to_out cq·d + cq, norm 2cq, norm_context 2cc
//   GEGLU      net.0 8cq·cq + 8cq, net.2 cq·4cq + cq, norm 2cq
int64_t cngmf_fusion_count(int64_t cq, int64_t cc, int64_t d, bool lcpe) {
    const int64_t cpe = lcpe ? 4 * cq + 4 * cc : 0;
    const int64_t attn = d * cq + 2 * d * cc + cq * d + cq + 2 * cq + 2 * cc;
    const int64_t ff = 8 * cq * cq + 8 * cq + 4 * cq * cq + cq + 2 * cq;
    return cpe + attn + ff;
}

// The two backbones behind one interface: a model with `layers` blocks of `channels`, built after
// torch::manual_seed(seed).
struct CnGMFCase {
    std::string who;           // the name validate_gmf_images reports
    std::string block_prefix;  // the plain block's key, "blocks.PointCN_layer_" / "ResNet_block_"
    std::function<std::shared_ptr<Backbone>(int64_t layers, int64_t channels, const GMFOptions&,
                                            uint64_t seed)>
        make;
};

CnGMFCase cngmf_pointcn_case() {
    return {"PointCN (GMF)", "blocks.PointCN_layer_",
            [](int64_t layers, int64_t channels, const GMFOptions& gmf, uint64_t seed) {
                torch::manual_seed(seed);
                return std::static_pointer_cast<Backbone>(std::make_shared<PointCNImpl>(
                    PointCNOptions().num_layers(layers).num_channels(channels).gmf(gmf)));
            }};
}

CnGMFCase cngmf_regnet3d_case() {
    return {"3DRegNet (GMF)", "blocks.ResNet_block_",
            [](int64_t layers, int64_t channels, const GMFOptions& gmf, uint64_t seed) {
                torch::manual_seed(seed);
                return std::static_pointer_cast<Backbone>(std::make_shared<RegNet3DImpl>(
                    RegNet3DOptions().num_blocks(layers).num_channels(channels).gmf(gmf)));
            }};
}

GMFOptions cngmf_on() { return GMFOptions().enabled(true); }

// (1) GMF off: the same keys, shapes and values as the default (plain) model built from the same
// seed, nothing of GMF's, and the same outputs bit for bit.
void cngmf_check_off_is_plain(const CnGMFCase& c, size_t expected_entries) {
    const auto plain = c.make(2, 16, GMFOptions(), 5);
    const auto off = c.make(2, 16, GMFOptions().enabled(false).lcpe(false).dim_head(8), 5);
    const TensorDict a = state_dict(plain->module());
    const TensorDict b = state_dict(off->module());
    EXPECT_EQ(a.size(), expected_entries);
    ASSERT_EQ(a.size(), b.size());
    for (size_t i = 0; i < a.size(); ++i) {
        EXPECT_EQ(a[i].first, b[i].first);
        EXPECT_TRUE(torch::equal(a[i].second, b[i].second)) << a[i].first;
        EXPECT_EQ(a[i].first.find("fusion"), std::string::npos) << a[i].first;
        EXPECT_EQ(a[i].first.find("image_encoder"), std::string::npos) << a[i].first;
    }
    plain->module().eval();
    off->module().eval();
    torch::NoGradGuard no_grad;
    BackboneInput in = cngmf_input(2, 40, 6);
    const BackboneOutput x = plain->forward(in);
    in.src_image = torch::Tensor();  // GMF off ignores the images, and needs none
    in.tgt_image = torch::Tensor();
    const BackboneOutput y = off->forward(in);
    EXPECT_TRUE(torch::equal(x.logits, y.logits));
    EXPECT_TRUE(torch::equal(x.features, y.features));
    if (x.T_regressed.defined()) {
        EXPECT_TRUE(torch::equal(x.T_regressed, y.T_regressed));
    }
}

// (2) GMF on adds exactly image_encoder, fusion_layer_1 and blocks.fusion_layer_2_i (i < layers),
// keeps every plain key with its shape, and adds `expected_added` parameters.
void cngmf_check_added_modules(const CnGMFCase& c, int64_t layers, int64_t channels,
                               const GMFOptions& gmf, int64_t expected_added) {
    const auto off = c.make(layers, channels, GMFOptions(), 1);
    const auto on = c.make(layers, channels, gmf, 1);
    const auto off_shapes = cngmf_shapes(off->module());
    const auto on_shapes = cngmf_shapes(on->module());
    std::set<std::string> added_modules;
    for (const auto& [key, shape] : on_shapes) {
        const auto it = off_shapes.find(key);
        if (it != off_shapes.end()) {
            EXPECT_EQ(shape, it->second) << key;
            continue;
        }
        const size_t first = key.find('.');
        const size_t cut = key.rfind("blocks.", 0) == 0 ? key.find('.', first + 1) : first;
        added_modules.insert(key.substr(0, cut));
    }
    for (const auto& [key, shape] : off_shapes) EXPECT_EQ(on_shapes.count(key), 1u) << key;
    std::set<std::string> expected = {"image_encoder", "fusion_layer_1"};
    for (int64_t i = 0; i < layers; ++i) {
        expected.insert("blocks.fusion_layer_2_" + std::to_string(i));
    }
    EXPECT_EQ(added_modules, expected);
    // The encoder's 96 entries (gmf_layers_test), Fusion-1's 14 (no LCPE), 18 (or 14) per Fusion-2.
    const size_t per_fusion2 = gmf.lcpe() ? 18 : 14;
    EXPECT_EQ(on_shapes.size(),
              off_shapes.size() + 96 + 14 + per_fusion2 * static_cast<size_t>(layers));
    EXPECT_EQ(cngmf_parameter_count(on->module()) - cngmf_parameter_count(off->module()),
              expected_added);
}

// (3) With GMF on the images matter (logits, and `extra` such as the regression), and the output
// is a function of the seed and the input: the same again, and the same from a second model.
void cngmf_check_images_matter(const CnGMFCase& c) {
    const auto a = c.make(2, 16, cngmf_on(), 11);
    const auto b = c.make(2, 16, cngmf_on(), 11);
    a->module().eval();
    b->module().eval();
    torch::NoGradGuard no_grad;
    BackboneInput in = cngmf_input(2, 64, 12);
    const BackboneOutput x = a->forward(in);
    EXPECT_TRUE(torch::equal(x.logits, a->forward(in).logits));
    const BackboneOutput y = b->forward(in);
    EXPECT_TRUE(torch::equal(x.logits, y.logits));
    EXPECT_TRUE(torch::equal(x.features, y.features));

    // Another target image for set 1 only: set 1's logits move, set 0's do not (per-set fusion).
    in.tgt_image[1] = torch::rand({3, 48, 64});
    const BackboneOutput z = a->forward(in);
    EXPECT_TRUE(torch::equal(x.logits[0], z.logits[0]));
    const double moved = cngmf_max_abs(x.logits[1], z.logits[1]);
    EXPECT_GT(moved, 1e-3) << "max |Δlogit| = " << moved;
    if (x.T_regressed.defined()) {
        // The regression head pools the fused features, so it sees the image too.
        EXPECT_TRUE(torch::equal(x.T_regressed[0], z.T_regressed[0]));
        const double dT = cngmf_max_abs(x.T_regressed[1], z.T_regressed[1]);
        EXPECT_GT(dT, 1e-7) << "max |ΔT_regressed| = " << dT;
    }
}

// (4) The BCE of the logits trains the image encoder, Fusion-1 and every Fusion-2.
void cngmf_check_bce_reaches_encoder(const CnGMFCase& c) {
    const auto model = c.make(2, 16, cngmf_on(), 21);
    model->module().train();
    const BackboneInput in = cngmf_input(2, 64, 22);
    const BackboneOutput out = model->forward(in);
    torch::Tensor labels = torch::zeros({2, 64});
    labels.narrow(1, 0, 16).fill_(1.0f);
    torch::nn::functional::binary_cross_entropy_with_logits(out.logits, labels).backward();
    std::map<std::string, torch::Tensor> params;
    for (const auto& p : model->module().named_parameters()) params[p.key()] = p.value();
    std::vector<std::string> keys = {"image_encoder.backbone.conv1.weight",
                                     "fusion_layer_1.cross_attend_blocks.0.fn.to_q.weight"};
    for (int i = 0; i < 2; ++i) {
        keys.push_back("blocks.fusion_layer_2_" + std::to_string(i) + ".cpe.proj_q.weight");
        keys.push_back("blocks.fusion_layer_2_" + std::to_string(i) +
                       ".cross_attend_blocks.0.fn.to_kv.weight");
    }
    for (const std::string& key : keys) {
        ASSERT_EQ(params.count(key), 1u) << key;
        const torch::Tensor& g = params.at(key).grad();
        ASSERT_TRUE(g.defined()) << key;
        EXPECT_GT(g.abs().sum().item<double>(), 0.0) << key;
    }
}

std::string cngmf_error_of(const std::function<void()>& f) {
    try {
        f();
    } catch (const InvalidArgument& e) {
        return e.what();
    }
    return "(no InvalidArgument)";
}

// (5) Missing images are InvalidArgument naming the backbone and the field.
void cngmf_check_missing_images(const CnGMFCase& c) {
    const auto model = c.make(2, 16, cngmf_on(), 31);
    model->module().eval();
    torch::NoGradGuard no_grad;
    for (const char* field : {"src_image", "tgt_image"}) {
        BackboneInput in = cngmf_input(1, 32, 32);
        (std::string(field) == "src_image" ? in.src_image : in.tgt_image) = torch::Tensor();
        EXPECT_THAT(cngmf_error_of([&] { model->forward(in); }),
                    HasSubstr(c.who + ": BackboneInput." + field + " is undefined"));
        EXPECT_THAT(cngmf_error_of([&] { model->infer(in); }),
                    HasSubstr(c.who + ": BackboneInput." + field + " is undefined"));
    }
    BackboneInput in = cngmf_input(2, 32, 33);
    in.src_image = torch::rand({1, 3, 48, 64});
    EXPECT_THAT(cngmf_error_of([&] { model->forward(in); }),
                HasSubstr("src_image has shape [1, 3, 48, 64], expected [2, 3, H, W]"));
}

// (6) infer() with GMF on: B = 2, N = 64, 64×48 images.
BackboneOutput cngmf_check_infer(const CnGMFCase& c) {
    const auto model = c.make(2, 16, cngmf_on(), 41);
    model->module().eval();
    torch::NoGradGuard no_grad;
    const BackboneInput in = cngmf_input(2, 64, 42);
    const BackboneOutput out = model->infer(in);
    EXPECT_EQ(out.logits.sizes(), (std::vector<int64_t>{2, 64}));
    EXPECT_EQ(out.features.sizes(), (std::vector<int64_t>{2, 16, 64}));
    EXPECT_EQ(out.T_tgt_src.sizes(), (std::vector<int64_t>{2, 4, 4}));
    EXPECT_EQ(out.inlier_mask.sizes(), (std::vector<int64_t>{2, 64}));
    EXPECT_EQ(out.status.size(), 2u);
    EXPECT_TRUE(torch::isfinite(out.T_tgt_src).all().item<bool>());
    for (int64_t b = 0; b < 2; ++b) {
        const torch::Tensor R = out.T_tgt_src[b].narrow(0, 0, 3).narrow(1, 0, 3);
        EXPECT_LT((R.matmul(R.t()) - torch::eye(3)).abs().max().item<double>(), 1e-5);
        EXPECT_NEAR(torch::det(R).item<double>(), 1.0, 1e-5);
    }
    return out;
}

// ---- pointcn --------------------------------------------------------------------------------

// Plain pointcn, 2 blocks of 16: layer0 (2) + 2 × [conv (2), BN (2 + 3 buffers)] + head (6).
TEST(PointCNGMF, GMFOffIsThePlainModel) {
    cngmf_check_off_is_plain(cngmf_pointcn_case(), 2 + 2 * 7 + 6);
    BackboneConfig config;
    EXPECT_FALSE(PointCNOptions::from_config(config).gmf().enabled());
    config.gmf = true;
    EXPECT_TRUE(PointCNOptions::from_config(config).gmf().enabled());
}

// Full size (12 blocks of 128): ResNet34 to layer2 1,347,904 parameters (its 1,351,104 values
// less the 3,200 BN statistics), Fusion-1 231,424, each Fusion-2 232,448 (the README's 13 fusion
// layers of GMF_PointDSC: 231,424 + 12 × 232,448 = 3,020,800) → 4,368,704 added to the plain
// 207,329 (layer0 896, 12 × 16,768 blocks, head 5,217).
TEST(PointCNGMF, GMFOnAddsTheEncoderFusion1AndOneFusion2PerBlock) {
    EXPECT_EQ(cngmf_fusion_count(128, 128, 64, false), 231424);
    EXPECT_EQ(cngmf_fusion_count(128, 128, 64, true), 232448);
    const CnGMFCase c = cngmf_pointcn_case();
    cngmf_check_added_modules(c, 12, 128, cngmf_on(), 1347904 + 231424 + 12 * 232448);
    EXPECT_EQ(cngmf_parameter_count(c.make(12, 128, GMFOptions(), 1)->module()), 207329);
    EXPECT_EQ(cngmf_parameter_count(c.make(12, 128, cngmf_on(), 1)->module()), 4576033);
    // Small: 2 blocks of 16, head width 8: Fusion-1 202,752, Fusion-2 6,432 (5,856 without LCPE).
    EXPECT_EQ(cngmf_fusion_count(128, 128, 8, false), 202752);
    EXPECT_EQ(cngmf_fusion_count(16, 128, 8, true), 6432);
    EXPECT_EQ(cngmf_fusion_count(16, 128, 8, false), 5856);
    cngmf_check_added_modules(c, 2, 16, cngmf_on().dim_head(8), 1347904 + 202752 + 2 * 6432);
    cngmf_check_added_modules(c, 2, 16, cngmf_on().dim_head(8).lcpe(false),
                              1347904 + 202752 + 2 * 5856);
}

TEST(PointCNGMF, ImagesChangeTheLogitsAndEqualInputsGiveEqualOutputs) {
    cngmf_check_images_matter(cngmf_pointcn_case());
}

TEST(PointCNGMF, BceGradientReachesTheImageEncoder) {
    cngmf_check_bce_reaches_encoder(cngmf_pointcn_case());
}

TEST(PointCNGMF, MissingImagesAreErrorsNamingTheField) {
    cngmf_check_missing_images(cngmf_pointcn_case());
    PointCN plain(PointCNOptions().num_layers(1).num_channels(8));
    EXPECT_THAT(cngmf_error_of([&] {
                    plain->image_context(torch::rand({1, 3, 48, 64}), torch::rand({1, 3, 48, 64}));
                }),
                HasSubstr("GMF is off (PointCNOptions.gmf)"));
}

TEST(PointCNGMF, InferWorksWithGMF) { cngmf_check_infer(cngmf_pointcn_case()); }

// F_i is the Fusion-1 of the two images, and each block's output is Fusion2(F_i, block(feat)).
TEST(PointCNGMF, EachBlockIsFollowedByItsFusion2) {
    torch::manual_seed(51);
    PointCN model(PointCNOptions().num_layers(2).num_channels(16).gmf(cngmf_on()));
    model->eval();
    torch::NoGradGuard no_grad;
    const BackboneInput in = cngmf_input(2, 48, 52);
    const torch::Tensor F_i = model->image_context(in.src_image, in.tgt_image);
    EXPECT_EQ(F_i.sizes(), (std::vector<int64_t>{2, 48, 128}));  // (48/8)·(64/8) tokens
    torch::Tensor feat = model->layer0->forward(in.corr.permute({0, 2, 1}));
    for (size_t i = 0; i < 2; ++i) {
        feat = model->pointcn[i]->forward(feat);
        feat = model->fusion_layer_2[i]->forward(feat.permute({0, 2, 1}), F_i).permute({0, 2, 1});
    }
    const BackboneOutput out = model->forward(in);
    EXPECT_TRUE(torch::equal(out.features, feat));
    EXPECT_TRUE(torch::equal(out.logits, model->classification->forward(feat).squeeze(1)));
}

// clone() relinks the per-block handles into the copy (a ModuleDict's clone replaces its
// elements): the copy computes the same and shares no block with the original.
TEST(PointCNGMF, CloneComputesTheSameWithItsOwnBlocks) {
    torch::manual_seed(61);
    PointCN model(PointCNOptions().num_layers(2).num_channels(16).gmf(cngmf_on()));
    auto copy = std::dynamic_pointer_cast<PointCNImpl>(model->clone());
    ASSERT_TRUE(copy);
    for (size_t i = 0; i < 2; ++i) {
        const std::string n = std::to_string(i);
        EXPECT_EQ(copy->pointcn[i].ptr().get(), (*copy->blocks)["PointCN_layer_" + n].get());
        EXPECT_EQ(copy->fusion_layer_2[i].ptr().get(),
                  (*copy->blocks)["fusion_layer_2_" + n].get());
        EXPECT_NE(copy->fusion_layer_2[i].ptr().get(), model->fusion_layer_2[i].ptr().get());
    }
    model->eval();
    copy->eval();
    torch::NoGradGuard no_grad;
    const BackboneInput in = cngmf_input(1, 40, 62);
    EXPECT_TRUE(torch::equal(model->forward(in).logits, copy->forward(in).logits));
}

// ---- 3dregnet -------------------------------------------------------------------------------

// Plain 3dregnet, 2 blocks of 16: layer0 (2) + 2 × [2 convs (4), 2 BNs (4 + 6 buffers)] +
// classification (2) + regression conv, fc, out (6).
TEST(RegNet3DGMF, GMFOffIsThePlainModel) {
    cngmf_check_off_is_plain(cngmf_regnet3d_case(), 2 + 2 * 14 + 2 + 6);
    BackboneConfig config;
    EXPECT_FALSE(RegNet3DOptions::from_config(config).gmf().enabled());
    config.gmf = true;
    EXPECT_TRUE(RegNet3DOptions::from_config(config).gmf().enabled());
}

// Full size: the same 4,368,704 added to the plain 1,824,599 (layer0 896, 12 × 33,536 blocks,
// classification 129, regression conv 80, fc 8·11·63·256 + 256 = 1,419,520, out 1,542).
TEST(RegNet3DGMF, GMFOnAddsTheEncoderFusion1AndOneFusion2PerBlock) {
    const CnGMFCase c = cngmf_regnet3d_case();
    cngmf_check_added_modules(c, 12, 128, cngmf_on(), 1347904 + 231424 + 12 * 232448);
    EXPECT_EQ(cngmf_parameter_count(c.make(12, 128, GMFOptions(), 1)->module()), 1824599);
    EXPECT_EQ(cngmf_parameter_count(c.make(12, 128, cngmf_on(), 1)->module()), 6193303);
    cngmf_check_added_modules(c, 2, 16, cngmf_on().dim_head(8), 1347904 + 202752 + 2 * 6432);
}

TEST(RegNet3DGMF, ImagesChangeTheLogitsAndTheRegression) {
    cngmf_check_images_matter(cngmf_regnet3d_case());
}

TEST(RegNet3DGMF, BceGradientReachesTheImageEncoder) {
    cngmf_check_bce_reaches_encoder(cngmf_regnet3d_case());
}

TEST(RegNet3DGMF, MissingImagesAreErrorsNamingTheField) {
    cngmf_check_missing_images(cngmf_regnet3d_case());
    RegNet3D plain(RegNet3DOptions().num_blocks(2).num_channels(8));
    EXPECT_THAT(cngmf_error_of([&] {
                    plain->image_context(torch::rand({1, 3, 48, 64}), torch::rand({1, 3, 48, 64}));
                }),
                HasSubstr("GMF is off (RegNet3DOptions.gmf)"));
}

TEST(RegNet3DGMF, InferWorksWithGMF) {
    const BackboneOutput out = cngmf_check_infer(cngmf_regnet3d_case());
    EXPECT_TRUE(torch::equal(out.T_tgt_src, out.T_regressed));  // RegNet3DSolver::kRegression
}

// Each ResNet block is followed by its Fusion-2, and the regression pools the fused features.
TEST(RegNet3DGMF, EachBlockIsFollowedByItsFusion2BeforeThePool) {
    torch::manual_seed(71);
    RegNet3D model(RegNet3DOptions().num_blocks(2).num_channels(16).gmf(cngmf_on()));
    model->eval();
    torch::NoGradGuard no_grad;
    const BackboneInput in = cngmf_input(2, 48, 72);
    const torch::Tensor F_i = model->image_context(in.src_image, in.tgt_image);
    torch::Tensor feat = model->layer0->forward(in.corr.permute({0, 2, 1}));
    std::vector<torch::Tensor> pooled = {std::get<0>(feat.max(2))};
    for (size_t i = 0; i < 2; ++i) {
        feat = model->resnet[i]->forward(feat);
        feat = model->fusion_layer_2[i]->forward(feat.permute({0, 2, 1}), F_i).permute({0, 2, 1});
        pooled.push_back(std::get<0>(feat.max(2)));
    }
    torch::Tensor g = torch::nn::functional::instance_norm(
        torch::stack(pooled, 1), torch::nn::functional::InstanceNormFuncOptions().eps(1e-3));
    g = torch::relu(model->regression_conv->forward(g.unsqueeze(1)));
    g = torch::relu(model->regression_fc->forward(g.flatten(1)));
    const BackboneOutput out = model->forward(in);
    EXPECT_TRUE(torch::equal(out.features, feat));
    EXPECT_TRUE(torch::equal(
        out.T_regressed, regnet3d_pose_to_transform(model->regression_out->forward(g), in)));
}

TEST(RegNet3DGMF, CloneComputesTheSameWithItsOwnBlocks) {
    torch::manual_seed(81);
    RegNet3D model(RegNet3DOptions().num_blocks(2).num_channels(16).gmf(cngmf_on()));
    auto copy = std::dynamic_pointer_cast<RegNet3DImpl>(model->clone());
    ASSERT_TRUE(copy);
    for (size_t i = 0; i < 2; ++i) {
        const std::string n = std::to_string(i);
        EXPECT_EQ(copy->resnet[i].ptr().get(), (*copy->blocks)["ResNet_block_" + n].get());
        EXPECT_EQ(copy->fusion_layer_2[i].ptr().get(),
                  (*copy->blocks)["fusion_layer_2_" + n].get());
        EXPECT_NE(copy->resnet[i].ptr().get(), model->resnet[i].ptr().get());
    }
    model->eval();
    copy->eval();
    torch::NoGradGuard no_grad;
    const BackboneInput in = cngmf_input(1, 40, 82);
    const BackboneOutput a = model->forward(in);
    const BackboneOutput b = copy->forward(in);
    EXPECT_TRUE(torch::equal(a.logits, b.logits));
    EXPECT_TRUE(torch::equal(a.T_regressed, b.T_regressed));
}

}  // namespace
}  // namespace gmf::models
