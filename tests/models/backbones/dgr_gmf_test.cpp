// SPDX-License-Identifier: MIT
// GMF-DGR (spec §3–§4, issue 4 item 3): with GMF off the plain DGR (keys and outputs); with GMF on
// the inlier model owns img_encoder, image_fusion (Fusion-1) and perceiver_io (Fusion-2 on the
// stride-8 bottleneck) with the hand-counted parameters; Fusion-2 replaces each set's bottleneck
// features using that set's own images; images steer the logits; determinism; gradients reach the
// image encoder; missing images are named; infer() on two sets of different layouts. Widths
// C = 16 (4/8/16/32) keep it fast.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cstdio>
#include <functional>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "gmf/core/error.hpp"
#include "gmf/models/backbones/dgr.hpp"
#include "gmf/models/state_dict.hpp"

namespace gmf::models::dgr_gmf_test {
namespace {

using ::testing::HasSubstr;

constexpr int64_t kWidth = 16;  // C: widths 4/8/16/32, bottleneck 2C = 32, Fusion-2 head C = 16

DGROptions dgr_gmf_options(bool gmf, int64_t c = kWidth) {
    BackboneConfig config;
    config.num_channels = c;
    config.gmf = gmf;
    return DGROptions::from_config(config);
}

struct GMFDgrBatch {
    BackboneInput input;
    torch::Tensor labels;  // [B, N] 0/1
};

// Set b: p uniform in a cube of side extents[b] (so the sets have different numbers of voxels),
// q = R p + t for 40% inliers and uniform otherwise; images uniform in [0, 1], 48×64 (6×8 tokens).
GMFDgrBatch gmf_dgr_batch(const std::vector<double>& extents, int64_t n, uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    const Eigen::Matrix3d R =
        Eigen::AngleAxisd(0.5, Eigen::Vector3d(1, -1, 2).normalized()).toRotationMatrix();
    const Eigen::Vector3d t(0.2, 0.1, -0.3);
    const auto b = static_cast<int64_t>(extents.size());
    torch::Tensor src = torch::empty({b, n, 3});
    torch::Tensor tgt = torch::empty({b, n, 3});
    GMFDgrBatch out;
    out.labels = torch::zeros({b, n});
    for (int64_t i = 0; i < b; ++i) {
        const double e = extents[static_cast<size_t>(i)];
        for (int64_t j = 0; j < n; ++j) {
            const Eigen::Vector3d p(e * unit(rng), e * unit(rng), e * unit(rng));
            const bool inlier = unit(rng) < 0.4;
            const Eigen::Vector3d q =
                inlier ? Eigen::Vector3d(R * p + t)
                       : Eigen::Vector3d(e * unit(rng), e * unit(rng), e * unit(rng));
            for (int d = 0; d < 3; ++d) {
                src[i][j][d] = static_cast<float>(p[d]);
                tgt[i][j][d] = static_cast<float>(q[d]);
            }
            out.labels[i][j] = inlier ? 1.f : 0.f;
        }
    }
    out.input = BackboneInput::from_points(src, tgt);
    torch::manual_seed(seed);
    out.input.src_image = torch::rand({b, 3, 48, 64});
    out.input.tgt_image = torch::rand({b, 3, 48, 64});
    return out;
}

double gmf_dgr_max_abs(const torch::Tensor& a, const torch::Tensor& b) {
    return (a.to(torch::kFloat64) - b.to(torch::kFloat64)).abs().max().item<double>();
}

std::string gmf_dgr_error_of(const std::function<void()>& f) {
    try {
        f();
    } catch (const InvalidArgument& e) {
        return e.what();
    }
    return "(no InvalidArgument)";
}

bool is_gmf_key(const std::string& key) {
    for (const char* p : {"inlier_model.perceiver_io.", "inlier_model.img_encoder.",
                          "inlier_model.image_fusion."}) {
        if (key.rfind(p, 0) == 0) return true;
    }
    return false;
}

int64_t count_with_prefix(torch::nn::Module& m, const std::string& prefix) {
    int64_t n = 0;
    for (const auto& p : m.named_parameters()) {
        if (p.key().rfind(prefix, 0) == 0) n += p.value().numel();
    }
    return n;
}

// A fusion layer's parameters by hand (spec §3): queries q wide, context c wide, one head of dh.
int64_t fusion_layer_params(int64_t q, int64_t c, int64_t dh, bool lcpe) {
    const int64_t attention = q * dh                           // to_q, no bias
                              + c * 2 * dh                     // to_kv, no bias
                              + dh * q + q                     // to_out
                              + 2 * q + 2 * c;                 // norm, norm_context
    const int64_t ff = q * 8 * q + 8 * q                       // Linear(q, 8q)
                       + 4 * q * q + q                         // Linear(4q, q)
                       + 2 * q;                                // norm
    const int64_t cpe = lcpe ? (3 * q + q) + (3 * c + c) : 0;  // depthwise k = 3 + bias, twice
    return attention + ff + cpe;
}

// torchvision ResNet34's conv1, bn1, layer1 (3 × 64) and layer2 (4 × 128, downsample in block 0).
int64_t resnet34_to_layer2_params() {
    const int64_t stem = 64 * 3 * 7 * 7 + 2 * 64;
    const int64_t layer1 = 3 * (2 * 64 * 64 * 9 + 2 * 2 * 64);
    const int64_t layer2 = (64 * 128 * 9 + 128 * 128 * 9 + 2 * 2 * 128 + 64 * 128 + 2 * 128) +
                           3 * (2 * 128 * 128 * 9 + 2 * 2 * 128);
    return stem + layer1 + layer2;
}

std::vector<int64_t> sites_per_set(const sparse::SparseTensor& x, int64_t sets) {
    std::vector<int64_t> n(static_cast<size_t>(sets), 0);
    const torch::Tensor c = x.coordinates();
    for (int64_t i = 0; i < c.size(0); ++i) ++n[static_cast<size_t>(c[i][0].item<int32_t>())];
    return n;
}

TEST(DGRGMF, FromConfigScalesFusionTwoWithTheWidth) {
    // C = 128 (ResUNetBN2C): bottleneck 256, Fusion-2 head 128 — the spec's latent 256 / head 128.
    const DGROptions full = dgr_gmf_options(true, 128);
    EXPECT_TRUE(full.gmf().enabled());
    EXPECT_TRUE(full.gmf().lcpe());
    EXPECT_EQ(full.gmf().dim_head(), 128);
    EXPECT_EQ(full.network().channels().back(), 256);
    EXPECT_EQ(DGROptions().gmf().dim_head(), 128);  // the default network is ResUNetBN2C too
    EXPECT_FALSE(DGROptions().gmf().enabled());
    EXPECT_FALSE(dgr_gmf_options(false, 128).gmf().enabled());
    EXPECT_EQ(dgr_gmf_options(true, kWidth).gmf().dim_head(), kWidth);
    // The full-size Fusion-2 by itself (the 236 M-parameter network is not built here).
    int64_t full_fusion2 = 0;
    FusionLayer f2(fusion2_options(full.gmf(), 256));
    for (const auto& p : f2->parameters()) full_fusion2 += p.numel();
    EXPECT_EQ(full_fusion2, fusion_layer_params(256, 128, 128, true));
    EXPECT_EQ(full_fusion2, 890112);
    std::printf("      Fusion-2 at C = 128 (latent 256, head 128, LCPE): %lld parameters\n",
                static_cast<long long>(full_fusion2));
}

TEST(DGRGMF, GMFOffIsThePlainModel) {
    // The same network configured by hand (no from_config, GMFOptions untouched) and through
    // from_config with gmf = false: same keys, same initial weights, bit-equal outputs, and
    // images in the input are ignored.
    DGROptions by_hand;
    by_hand.network().channels({4, 8, 16, 32}).tr_channels({8, 8, 8, 16});
    torch::manual_seed(11);
    DGR plain(by_hand);
    torch::manual_seed(11);
    DGR off(dgr_gmf_options(false));
    const TensorDict a = state_dict(*plain);
    const TensorDict b = state_dict(*off);
    ASSERT_EQ(a.size(), b.size());
    for (size_t i = 0; i < a.size(); ++i) {
        EXPECT_EQ(a[i].first, b[i].first);
        EXPECT_TRUE(torch::equal(a[i].second, b[i].second)) << a[i].first;
        EXPECT_FALSE(is_gmf_key(a[i].first)) << a[i].first;
    }
    EXPECT_EQ(plain->named_parameters().size(), 66u);
    EXPECT_FALSE(off->inlier_model->perceiver_io);
    EXPECT_FALSE(off->inlier_model->img_encoder);
    EXPECT_FALSE(off->inlier_model->image_fusion);

    GMFDgrBatch batch = gmf_dgr_batch({1.5, 0.8}, 200, 12);
    plain->train();
    off->train();
    torch::NoGradGuard no_grad;
    const DGRForward with_images = off->forward_detailed(batch.input);
    EXPECT_FALSE(with_images.image_context.defined());
    BackboneInput no_images = batch.input;
    no_images.src_image = torch::Tensor();
    no_images.tgt_image = torch::Tensor();
    const torch::Tensor reference = plain->forward(no_images).logits;
    EXPECT_TRUE(torch::equal(with_images.logits, reference));
    EXPECT_TRUE(torch::equal(off->forward(no_images).logits, reference));
}

TEST(DGRGMF, GMFOnAddsTheEncoderAndBothFusionLayers) {
    torch::manual_seed(21);
    DGR plain(dgr_gmf_options(false));
    DGR on(dgr_gmf_options(true));
    // The plain keys, in the plain order, plus the three GMF modules; perceiver_io sits between
    // norm4 and block4 (the reference's attribute order), the other two after final.
    std::vector<std::string> plain_keys, shared_keys;
    for (const auto& [key, t] : state_dict(*plain)) plain_keys.push_back(key);
    std::vector<std::string> on_keys;
    for (const auto& [key, t] : state_dict(*on)) {
        on_keys.push_back(key);
        if (!is_gmf_key(key)) shared_keys.push_back(key);
    }
    EXPECT_EQ(shared_keys, plain_keys);
    std::vector<std::string> order;
    for (const auto& p : on->named_parameters()) order.push_back(p.key());
    const auto at = [&](const std::string& k) {
        return std::find(order.begin(), order.end(), k) - order.begin();
    };
    EXPECT_EQ(at("inlier_model.perceiver_io.cpe.proj_q.weight"),
              at("inlier_model.norm4.bn.bias") + 1);
    EXPECT_EQ(at("inlier_model.img_encoder.backbone.conv1.weight"),
              at("inlier_model.final.bias") + 1);

    // Parameter counts by hand (spec §3): Fusion-2 queries 2C = 32 wide, head C = 16, LCPE;
    // Fusion-1 128 → 128, head 64, no LCPE; ResNet34 to layer2.
    const int64_t fusion2 = count_with_prefix(*on, "inlier_model.perceiver_io.");
    const int64_t fusion1 = count_with_prefix(*on, "inlier_model.image_fusion.");
    const int64_t encoder = count_with_prefix(*on, "inlier_model.img_encoder.");
    EXPECT_EQ(fusion2, fusion_layer_params(2 * kWidth, 128, kWidth, true));
    EXPECT_EQ(fusion2, 18752);
    EXPECT_EQ(fusion1, fusion_layer_params(128, 128, 64, false));
    EXPECT_EQ(fusion1, 231424);
    EXPECT_EQ(encoder, resnet34_to_layer2_params());
    EXPECT_EQ(encoder, 1347904);
    const int64_t plain_count = count_with_prefix(*plain, "");
    EXPECT_EQ(count_with_prefix(*on, ""), plain_count + fusion2 + fusion1 + encoder);
    std::printf(
        "      C = %lld: plain %lld parameters; GMF adds Fusion-2 %lld, Fusion-1 %lld, "
        "encoder %lld\n",
        static_cast<long long>(kWidth), static_cast<long long>(plain_count),
        static_cast<long long>(fusion2), static_cast<long long>(fusion1),
        static_cast<long long>(encoder));

    // Shapes of the reference's layers (nn.Linear weight = [out, in]).
    std::map<std::string, std::vector<int64_t>> shapes;
    for (const auto& p : on->named_parameters()) shapes[p.key()] = p.value().sizes().vec();
    const std::string f2 = "inlier_model.perceiver_io.";
    EXPECT_EQ(shapes.at(f2 + "cross_attend_blocks.0.fn.to_q.weight"),
              (std::vector<int64_t>{16, 32}));
    EXPECT_EQ(shapes.at(f2 + "cross_attend_blocks.0.fn.to_kv.weight"),
              (std::vector<int64_t>{32, 128}));
    EXPECT_EQ(shapes.at(f2 + "cross_attend_blocks.0.fn.to_out.weight"),
              (std::vector<int64_t>{32, 16}));
    EXPECT_EQ(shapes.at(f2 + "cpe.proj_q.weight"), (std::vector<int64_t>{32, 1, 3}));
    EXPECT_EQ(shapes.at(f2 + "cpe.proj_content.weight"), (std::vector<int64_t>{128, 1, 3}));
    EXPECT_EQ(shapes.at("inlier_model.image_fusion.cross_attend_blocks.0.fn.to_q.weight"),
              (std::vector<int64_t>{64, 128}));
    EXPECT_EQ(shapes.count("inlier_model.image_fusion.cpe.proj_q.weight"), 0u);

    // A clone keeps the GMF layers (they are registered in reset()).
    auto copy = std::dynamic_pointer_cast<DGRImpl>(on->clone());
    ASSERT_TRUE(copy);
    EXPECT_EQ(state_dict(*copy).size(), on_keys.size());
}

// Fusion-2 written out per set on the plain network's bottleneck: the GMF model's stride-8
// features of set b are perceiver_io(context = F_i[b], queries = set b's rows in site order).
TEST(DGRGMF, FusionTwoReplacesEachSetsBottleneckWithItsOwnImages) {
    torch::manual_seed(31);
    DGR on(dgr_gmf_options(true));
    DGR plain(dgr_gmf_options(false));
    TensorDict shared;
    for (auto& [key, t] : state_dict(*on)) {
        if (!is_gmf_key(key)) shared.emplace_back(key, t);
    }
    load_state_dict(*plain, shared, "the GMF model");
    on->train();
    plain->train();
    const GMFDgrBatch batch = gmf_dgr_batch({1.5, 0.6}, 250, 32);
    torch::NoGradGuard no_grad;
    sparse::SparseTensor before;
    plain->forward_detailed(batch.input, [&](const sparse::SparseTensor& s8) {
        before = s8;
        return s8;
    });
    const DGRForward f = on->forward_detailed(batch.input);
    const sparse::SparseTensor& after = f.network.bottleneck;
    ASSERT_EQ(f.image_context.sizes(), (std::vector<int64_t>{2, 48, 128}));
    ASSERT_TRUE(torch::equal(before.coordinates(), after.coordinates()));
    const std::vector<int64_t> sites = sites_per_set(after, 2);
    std::printf("      bottleneck sites per set: %lld, %lld\n", static_cast<long long>(sites[0]),
                static_cast<long long>(sites[1]));
    EXPECT_NE(sites[0], sites[1]);

    const torch::Tensor batch_index = after.coordinates().select(1, 0).to(torch::kInt64);
    double worst = 0, change = 0;
    for (int64_t b = 0; b < 2; ++b) {
        const torch::Tensor rows = (batch_index == b).nonzero().squeeze(1);
        const torch::Tensor queries = before.features().index_select(0, rows).unsqueeze(0);
        const torch::Tensor expected =
            on->inlier_model->perceiver_io->forward(queries, f.image_context.narrow(0, b, 1))
                .squeeze(0);
        const torch::Tensor got = after.features().index_select(0, rows);
        worst = std::max(worst, gmf_dgr_max_abs(got, expected));
        change = std::max(change, gmf_dgr_max_abs(got, queries.squeeze(0)));
        // The other pair's images would give other features.
        const torch::Tensor other =
            on->inlier_model->perceiver_io->forward(queries, f.image_context.narrow(0, 1 - b, 1))
                .squeeze(0);
        EXPECT_GT(gmf_dgr_max_abs(got, other), 1e-3);
    }
    std::printf("      |GMF bottleneck - Fusion-2 by hand| = %.3g, fusion changed by %.3g\n", worst,
                change);
    EXPECT_LT(worst, 1e-6);
    EXPECT_GT(change, 1e-2);
}

TEST(DGRGMF, ChangingOneImageChangesTheLogits) {
    torch::manual_seed(41);
    DGR on(dgr_gmf_options(true));
    GMFDgrBatch batch = gmf_dgr_batch({1.5, 0.8}, 200, 42);
    torch::NoGradGuard no_grad;
    // Train mode: batch-norm statistics keep every level O(1) (fresh running statistics would
    // shrink the decoder towards final.bias).
    on->train();
    const torch::Tensor base = on->forward(batch.input).logits;
    // The source image enters only as Fusion-1's keys/values, and the untrained attention is
    // nearly uniform (≈ the tokens' mean value), so another noise image of the same statistics
    // would barely move F_i: the new source image is a uniform grey one.
    BackboneInput changed = batch.input;
    changed.src_image = batch.input.src_image.clone();
    changed.src_image[0] = torch::full({3, 48, 64}, 0.5);
    const double d_src = gmf_dgr_max_abs(on->forward(changed).logits[0], base[0]);
    changed = batch.input;
    changed.tgt_image = batch.input.tgt_image.clone();
    changed.tgt_image[0] = 1.0 - changed.tgt_image[0];
    const double d_tgt = gmf_dgr_max_abs(on->forward(changed).logits[0], base[0]);
    std::printf(
        "      max |Δ logit| of set 0: grey source image %.3g, inverted target image %.3g\n", d_src,
        d_tgt);
    EXPECT_GT(d_src, 1e-3);
    EXPECT_GT(d_tgt, 1e-3);

    // Eval mode: sets are independent, so set 1's images leave set 0's output exactly as it was.
    on->eval();
    const DGRForward e0 = on->forward_detailed(batch.input);
    changed = batch.input;
    changed.src_image = batch.input.src_image.clone();
    changed.src_image[1] = torch::rand({3, 48, 64});
    const DGRForward e1 = on->forward_detailed(changed);
    const torch::Tensor set0 =
        (e0.network.bottleneck.coordinates().select(1, 0) == 0).nonzero().squeeze(1);
    const torch::Tensor set1 =
        (e0.network.bottleneck.coordinates().select(1, 0) == 1).nonzero().squeeze(1);
    EXPECT_TRUE(torch::equal(e0.network.bottleneck.features().index_select(0, set0),
                             e1.network.bottleneck.features().index_select(0, set0)));
    EXPECT_TRUE(torch::equal(e0.logits[0], e1.logits[0]));
    EXPECT_GT(gmf_dgr_max_abs(e0.network.bottleneck.features().index_select(0, set1),
                              e1.network.bottleneck.features().index_select(0, set1)),
              1e-3);
}

TEST(DGRGMF, DeterministicWithAFixedSeed) {
    const GMFDgrBatch batch = gmf_dgr_batch({1.5, 1.0}, 200, 52);
    torch::manual_seed(51);
    DGR a(dgr_gmf_options(true));
    torch::manual_seed(51);
    DGR b(dgr_gmf_options(true));
    torch::NoGradGuard no_grad;
    // Eval first: each train-mode forward moves the running statistics.
    a->eval();
    b->eval();
    EXPECT_TRUE(torch::equal(a->forward(batch.input).logits, b->forward(batch.input).logits));
    a->train();
    b->train();
    const torch::Tensor la = a->forward(batch.input).logits;
    EXPECT_TRUE(torch::equal(la, b->forward(batch.input).logits));
    EXPECT_TRUE(torch::equal(la, a->forward(batch.input).logits));  // batch statistics: repeatable
}

TEST(DGRGMF, BceGradientReachesTheImageEncoder) {
    torch::manual_seed(61);
    DGR on(dgr_gmf_options(true));
    on->train();
    const GMFDgrBatch batch = gmf_dgr_batch({1.5, 0.8}, 200, 62);
    const torch::Tensor logits = on->forward(batch.input).logits;
    torch::binary_cross_entropy_with_logits(logits, batch.labels).backward();
    sparse::ResUNetImpl& net = *on->inlier_model;
    const auto grad_sum = [](const torch::Tensor& w) {
        return w.grad().defined() ? w.grad().abs().sum().item<double>() : -1.0;
    };
    const double g_encoder = grad_sum(net.img_encoder->backbone->conv1->weight);
    const double g_fusion1 = grad_sum(net.image_fusion->cross_attn().fn->to_q->weight);
    const double g_fusion2 = grad_sum(net.perceiver_io->cpe->proj_q->weight);
    std::printf("      Σ|grad|: encoder conv1 %.3g, Fusion-1 to_q %.3g, Fusion-2 LCPE %.3g\n",
                g_encoder, g_fusion1, g_fusion2);
    EXPECT_GT(g_encoder, 0);
    EXPECT_GT(g_fusion1, 0);
    EXPECT_GT(g_fusion2, 0);
    EXPECT_GT(grad_sum(net.conv1->kernel), 0);  // and through the decoder to the first layer
}

TEST(DGRGMF, MissingImagesAreNamed) {
    DGR on(dgr_gmf_options(true));
    GMFDgrBatch batch = gmf_dgr_batch({1.0, 1.0}, 50, 72);
    torch::NoGradGuard no_grad;
    BackboneInput in = batch.input;
    in.src_image = torch::Tensor();
    EXPECT_THAT(gmf_dgr_error_of([&] { on->forward(in); }),
                HasSubstr("DGR (GMF): BackboneInput.src_image is undefined"));
    in = batch.input;
    in.tgt_image = torch::Tensor();
    EXPECT_THAT(gmf_dgr_error_of([&] { on->infer(in); }),
                HasSubstr("DGR (GMF): BackboneInput.tgt_image is undefined"));
    in.tgt_image = torch::rand({1, 3, 48, 64});
    EXPECT_THAT(gmf_dgr_error_of([&] { on->forward(in); }),
                HasSubstr("tgt_image has shape [1, 3, 48, 64], expected [2, 3, H, W]"));
}

TEST(DGRGMF, InferOnTwoSetsOfDifferentLayouts) {
    torch::manual_seed(81);
    DGROptions o = dgr_gmf_options(true);
    o.ransac().max_iterations = 2000;  // the safeguard runs (untrained weights); keep it short
    DGR on(o);
    on->eval();
    const GMFDgrBatch batch = gmf_dgr_batch({1.6, 0.5}, 300, 82);
    const BackboneOutput out = on->infer(batch.input);
    EXPECT_EQ(out.T_tgt_src.sizes(), (std::vector<int64_t>{2, 4, 4}));
    EXPECT_EQ(out.logits.sizes(), (std::vector<int64_t>{2, 300}));
    EXPECT_EQ(out.features.sizes(), (std::vector<int64_t>{2, 8, 300}));  // tr_channels[0] = C/2
    EXPECT_EQ(out.inlier_mask.sizes(), (std::vector<int64_t>{2, 300}));
    ASSERT_EQ(out.status.size(), 2u);
    EXPECT_TRUE(torch::isfinite(out.T_tgt_src).all().item<bool>());
    torch::NoGradGuard no_grad;
    const DGRForward f = on->forward_detailed(batch.input);
    EXPECT_TRUE(torch::equal(f.logits, out.logits));
    const std::vector<int64_t> sites = sites_per_set(f.network.bottleneck, 2);
    std::printf("      infer: %lld voxels, bottleneck sites per set %lld / %lld\n",
                static_cast<long long>(f.num_voxels), static_cast<long long>(sites[0]),
                static_cast<long long>(sites[1]));
    EXPECT_NE(sites[0], sites[1]);
}

}  // namespace
}  // namespace gmf::models::dgr_gmf_test
