// SPDX-License-Identifier: MIT
// DGR's 6-D inlier model (spec §4): shapes and reference parameter names of ResUNetBN2C,
// determinism, one SGD step lowering BCE on a small synthetic set, the 0.05 weight clipping, the
// safeguard switch to RANSAC at Σw < max(200, 0.05·N), and the differentiable Procrustes.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <random>
#include <string>

#include "gmf/core/error.hpp"
#include "gmf/geometry/procrustes.hpp"
#include "gmf/models/backbones/dgr.hpp"

namespace gmf::models::dgr_test {
namespace {

struct SyntheticSet {
    BackboneInput input;
    torch::Tensor labels;  // [B, N] float 0/1
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
};

// p uniform in a 1.5 m cube (a 30-voxel span at v = 0.05), q = R p + t for inliers and uniform
// in the target cube for outliers.
SyntheticSet synthetic_set(int64_t b, int64_t n, double inlier_ratio, uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(0.0, 1.5);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    SyntheticSet s;
    const Eigen::Matrix3d R =
        Eigen::AngleAxisd(0.6, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
    const Eigen::Vector3d t(0.3, -0.2, 0.5);
    s.T.topLeftCorner<3, 3>() = R;
    s.T.topRightCorner<3, 1>() = t;
    torch::Tensor src = torch::empty({b, n, 3});
    torch::Tensor tgt = torch::empty({b, n, 3});
    s.labels = torch::zeros({b, n});
    for (int64_t i = 0; i < b; ++i) {
        for (int64_t j = 0; j < n; ++j) {
            const Eigen::Vector3d p(u(rng), u(rng), u(rng));
            const bool inlier = unit(rng) < inlier_ratio;
            const Eigen::Vector3d q =
                inlier ? Eigen::Vector3d(R * p + t) : Eigen::Vector3d(u(rng), u(rng), u(rng));
            for (int d = 0; d < 3; ++d) {
                src[i][j][d] = static_cast<float>(p[d]);
                tgt[i][j][d] = static_cast<float>(q[d]);
            }
            s.labels[i][j] = inlier ? 1.f : 0.f;
        }
    }
    s.input = BackboneInput::from_points(src, tgt);
    return s;
}

DGROptions small_dgr() {
    DGROptions o;
    o.network().channels({4, 8, 8, 16}).tr_channels({8, 8, 8, 8});
    return o;
}

double rotation_error_deg(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b) {
    const Eigen::Matrix3d r = a.topLeftCorner<3, 3>().transpose() * b.topLeftCorner<3, 3>();
    return std::acos(std::clamp((r.trace() - 1) / 2, -1.0, 1.0)) * 180.0 / 3.14159265358979323846;
}

TEST(DGR, ResUNetBN2CShapesAndReferenceNames) {
    torch::manual_seed(0);
    DGR dgr;  // the spec's configuration: ResUNetBN2C, 6-D, 1 -> 1
    const SyntheticSet s = synthetic_set(2, 300, 0.5, 1);
    dgr->eval();
    torch::NoGradGuard no_grad;
    const DGRForward f = dgr->forward_detailed(s.input);
    EXPECT_EQ(f.logits.sizes(), (std::vector<int64_t>{2, 300}));
    EXPECT_EQ(f.features.sizes(), (std::vector<int64_t>{2, 64, 300}));
    EXPECT_EQ(f.network.bottleneck.channels(), 256);
    EXPECT_EQ(f.network.bottleneck.tensor_stride(), std::vector<int64_t>(6, 8));
    EXPECT_EQ(f.num_voxels, f.network.out.size());
    EXPECT_TRUE(torch::isfinite(f.logits).all().item<bool>());

    std::map<std::string, std::vector<int64_t>> shapes;
    int64_t count = 0;
    for (const auto& p : dgr->named_parameters()) {
        shapes[p.key()] = p.value().sizes().vec();
        count += p.value().numel();
    }
    // ME's names and layouts: kernel [K, C_in, C_out], [C_in, C_out] for 1×1, bias [1, C_out].
    EXPECT_EQ(shapes.at("inlier_model.conv1.kernel"), (std::vector<int64_t>{729, 1, 32}));
    EXPECT_EQ(shapes.at("inlier_model.block4.conv2.kernel"), (std::vector<int64_t>{729, 256, 256}));
    EXPECT_EQ(shapes.at("inlier_model.conv4_tr.kernel"), (std::vector<int64_t>{729, 256, 128}));
    EXPECT_EQ(shapes.at("inlier_model.conv3_tr.kernel"), (std::vector<int64_t>{729, 256, 64}));
    EXPECT_EQ(shapes.at("inlier_model.conv2_tr.kernel"), (std::vector<int64_t>{729, 128, 64}));
    EXPECT_EQ(shapes.at("inlier_model.conv1_tr.kernel"), (std::vector<int64_t>{96, 64}));
    EXPECT_EQ(shapes.at("inlier_model.final.kernel"), (std::vector<int64_t>{64, 1}));
    EXPECT_EQ(shapes.at("inlier_model.final.bias"), (std::vector<int64_t>{1, 1}));
    EXPECT_EQ(shapes.at("inlier_model.norm4_tr.bn.weight"), (std::vector<int64_t>{128}));
    // 9 top-level convolutions + final's bias, 7 norms × (weight, bias), 7 blocks × 6.
    EXPECT_EQ(shapes.size(), 66u);
    // Σ over the 15 k = 3 convolutions of 729 · C_in · C_out, plus 1×1s, BN affine and bias.
    const int64_t k3 = 729 * (1 * 32 + 2 * 32 * 32 + 32 * 64 + 2 * 64 * 64 + 64 * 128 +
                              2 * 128 * 128 + 128 * 256 + 2 * 256 * 256 + 256 * 128 +
                              2 * 128 * 128 + 256 * 64 + 2 * 64 * 64 + 128 * 64 + 2 * 64 * 64);
    const int64_t bn = 2 * (32 * 3 + 64 * 3 + 128 * 3 + 256 * 3 + 128 * 3 + 64 * 3 + 64 * 3);
    EXPECT_EQ(count, k3 + 96 * 64 + 64 + 1 + bn);
    std::printf("      ResUNetBN2C (6-D): %lld parameters (%.0f MB float32)\n",
                static_cast<long long>(count), static_cast<double>(count) * 4 / 1e6);
    const auto buffers = dgr->named_buffers();
    EXPECT_NE(buffers.find("inlier_model.block1.norm2.bn.running_var"), nullptr);
}

TEST(DGR, ForwardIsDeterministic) {
    const SyntheticSet s = synthetic_set(1, 400, 0.4, 2);
    torch::manual_seed(5);
    DGR a(small_dgr());
    torch::manual_seed(5);
    DGR b(small_dgr());
    a->eval();
    b->eval();
    torch::NoGradGuard no_grad;
    const torch::Tensor la = a->forward(s.input).logits;
    EXPECT_TRUE(torch::equal(la, a->forward(s.input).logits));  // repeat
    EXPECT_TRUE(torch::equal(la, b->forward(s.input).logits));  // same seed, same weights
    // Train mode (batch statistics) is deterministic too.
    a->train();
    EXPECT_TRUE(torch::equal(a->forward(s.input).logits, a->forward(s.input).logits));
}

TEST(DGR, SgdStepsReduceBCEOnASyntheticSet) {
    torch::manual_seed(3);
    DGR dgr(small_dgr());
    dgr->train();
    const SyntheticSet s = synthetic_set(2, 250, 0.3, 3);
    // DGR's optimiser (spec §5): SGD lr 0.1, momentum 0.8, weight decay 1e-4.
    torch::optim::SGD sgd(dgr->parameters(),
                          torch::optim::SGDOptions(0.1).momentum(0.8).weight_decay(1e-4));
    std::vector<double> losses;
    for (int step = 0; step < 6; ++step) {
        const torch::Tensor logits = dgr->forward(s.input).logits;
        const torch::Tensor loss = torch::binary_cross_entropy_with_logits(logits, s.labels);
        losses.push_back(loss.item<double>());
        sgd.zero_grad();
        loss.backward();
        sgd.step();
    }
    std::printf("      BCE per step:");
    for (double l : losses) std::printf(" %.4f", l);
    std::printf("\n");
    for (size_t i = 1; i < losses.size(); ++i) EXPECT_LT(losses[i], losses[i - 1]);
    // Below the best constant predictor H(0.3) = 0.611: the logits separate the classes.
    EXPECT_LT(losses.back(), 0.61);
    {
        torch::NoGradGuard no_grad;
        const torch::Tensor logits = dgr->forward(s.input).logits;
        const double in = logits.masked_select(s.labels > 0.5).mean().item<double>();
        const double out = logits.masked_select(s.labels < 0.5).mean().item<double>();
        std::printf("      mean logit: inliers %.3f, outliers %.3f\n", in, out);
        EXPECT_GT(in, out);
    }
    // Gradients reach the first layer's kernel.
    EXPECT_GT(dgr->inlier_model->conv1->kernel.grad().abs().sum().item<double>(), 0);
}

TEST(DGR, WeightsAreClippedBelowFivePercent) {
    DGR dgr(small_dgr());
    const double logit_04 = std::log(0.04 / 0.96), logit_06 = std::log(0.06 / 0.94);
    const torch::Tensor w = dgr->weights(torch::tensor({logit_04, logit_06, 3.0}, torch::kFloat64));
    EXPECT_EQ(w[0].item<double>(), 0.0);
    EXPECT_NEAR(w[1].item<double>(), 0.06, 1e-12);
    EXPECT_NEAR(w[2].item<double>(), 1 / (1 + std::exp(-3.0)), 1e-12);
}

TEST(DGR, SafeguardRunsRansacWhenTheWeightSumIsSmall) {
    const SyntheticSet s = synthetic_set(1, 300, 0.6, 4);
    DGR dgr(small_dgr());
    dgr->eval();
    torch::NoGradGuard no_grad;
    const torch::Tensor logits = dgr->forward(s.input).logits;

    // All weights sigmoid(-20) < 0.05 -> clipped to 0 -> Σw = 0 < max(200, 15): RANSAC.
    const auto low = dgr->solve(s.input, torch::full_like(logits, -20.0));
    ASSERT_EQ(low.size(), 1u);
    EXPECT_TRUE(low[0].used_safeguard);
    EXPECT_EQ(low[0].weight_sum, 0.0);
    EXPECT_EQ(low[0].weight_threshold, 200.0);
    EXPECT_TRUE(low[0].valid) << low[0].reason;
    EXPECT_LT(rotation_error_deg(low[0].T_tgt_src, s.T), 1.0);

    // Weight 1 on the true inliers only: Σw ≈ 180 < 200 still falls back; with N = 300 at
    // weight 1 everywhere Σw = 300 >= 200 and Procrustes runs (and is wrong: outliers weigh in).
    const torch::Tensor oracle = s.labels * 40 - 20;
    const auto inl = dgr->solve(s.input, oracle);
    EXPECT_EQ(inl[0].used_safeguard, inl[0].weight_sum < 200);
    const auto all = dgr->solve(s.input, torch::full_like(logits, 20.0));
    EXPECT_FALSE(all[0].used_safeguard);
    EXPECT_NEAR(all[0].weight_sum, 300.0, 1e-3);
    EXPECT_TRUE(all[0].valid);

    // With enough inliers the oracle weights give the exact transform through Procrustes.
    const SyntheticSet big = synthetic_set(1, 600, 0.5, 5);
    const auto exact = dgr->solve(big.input, big.labels * 40 - 20);
    EXPECT_FALSE(exact[0].used_safeguard);
    EXPECT_LT(rotation_error_deg(exact[0].T_tgt_src, big.T), 1e-3);
    EXPECT_LT((exact[0].T_tgt_src.topRightCorner<3, 1>() - big.T.topRightCorner<3, 1>()).norm(),
              1e-4);

    // Without the safeguard (plain DGR) zero weights leave Procrustes nothing: invalid.
    DGROptions plain = small_dgr();
    plain.safeguard(false);
    DGR no_sg(plain);
    const auto none = no_sg->solve(s.input, torch::full_like(logits, -20.0));
    EXPECT_FALSE(none[0].used_safeguard);
    EXPECT_FALSE(none[0].valid);
    EXPECT_FALSE(none[0].reason.empty());

    // infer() reports it through the interface.
    const BackboneOutput out = dgr->infer(s.input);
    EXPECT_EQ(out.T_tgt_src.sizes(), (std::vector<int64_t>{1, 4, 4}));
    EXPECT_EQ(out.inlier_mask.sizes(), (std::vector<int64_t>{1, 300}));
    ASSERT_EQ(out.status.size(), 1u);
}

TEST(DGR, DuplicateCorrespondenceVoxelsShareOneLogit) {
    SyntheticSet s = synthetic_set(1, 100, 0.5, 6);
    // Correspondence 1 becomes a copy of correspondence 0: one 6-D voxel, one logit.
    s.input.src[0][1] = s.input.src[0][0];
    s.input.tgt[0][1] = s.input.tgt[0][0];
    s.input = BackboneInput::from_points(s.input.src, s.input.tgt);
    DGR dgr(small_dgr());
    dgr->eval();
    torch::NoGradGuard no_grad;
    const DGRForward f = dgr->forward_detailed(s.input);
    EXPECT_EQ(f.num_voxels, 99);
    EXPECT_EQ(f.logits[0][0].item<float>(), f.logits[0][1].item<float>());
}

TEST(DGR, BottleneckHookReplacesTheStride8Features) {
    const SyntheticSet s = synthetic_set(1, 200, 0.5, 7);
    DGR dgr(small_dgr());
    // Train mode: with fresh running statistics, eval mode shrinks every layer's output (each
    // 6-D convolution scales by ~1/sqrt(729 · C)), so the decoder would be ~0 either way.
    dgr->train();
    torch::NoGradGuard no_grad;
    const torch::Tensor plain = dgr->forward(s.input).logits;
    const auto zero = [](const sparse::SparseTensor& x) {
        return x.with_features(torch::zeros_like(x.features()));
    };
    EXPECT_FALSE(torch::equal(plain, dgr->forward_detailed(s.input, zero).logits));
    const auto narrow = [](const sparse::SparseTensor& x) {
        return x.with_features(x.features().narrow(1, 0, 1));
    };
    EXPECT_THROW(dgr->forward_detailed(s.input, narrow), InvalidArgument);
}

TEST(DGR, DifferentiableProcrustesMatchesTheDoubleSolver) {
    const SyntheticSet s = synthetic_set(1, 200, 0.7, 8);
    torch::manual_seed(8);
    const torch::Tensor w = (torch::rand({200}) * s.labels[0]).requires_grad_(true);
    const torch::Tensor T = weighted_procrustes_torch(s.input.src[0], s.input.tgt[0], w);
    std::vector<Eigen::Vector3d> src, tgt;
    std::vector<double> wd;
    for (int64_t i = 0; i < 200; ++i) {
        src.emplace_back(s.input.src[0][i][0].item<double>(), s.input.src[0][i][1].item<double>(),
                         s.input.src[0][i][2].item<double>());
        tgt.emplace_back(s.input.tgt[0][i][0].item<double>(), s.input.tgt[0][i][1].item<double>(),
                         s.input.tgt[0][i][2].item<double>());
        wd.push_back(w[i].item<double>());
    }
    const geometry::ProcrustesResult ref = geometry::weighted_procrustes(src, tgt, &wd);
    ASSERT_TRUE(ref.valid);
    double diff = 0;
    for (int r = 0; r < 4; ++r) {
        for (int c = 0; c < 4; ++c) {
            diff = std::max(diff, std::abs(T[r][c].item<double>() - ref.T_tgt_src(r, c)));
        }
    }
    EXPECT_LT(diff, 1e-5);
    // A loss on T reaches the weights.
    const torch::Tensor loss = (T.narrow(0, 0, 3) - torch::eye(4).narrow(0, 0, 3)).pow(2).sum();
    loss.backward();
    EXPECT_GT(w.grad().abs().sum().item<double>(), 0);
    EXPECT_TRUE(torch::isfinite(w.grad()).all().item<bool>());
    EXPECT_THROW(weighted_procrustes_torch(s.input.src[0], s.input.tgt[0], w.narrow(0, 0, 5)),
                 InvalidArgument);
}

}  // namespace
}  // namespace gmf::models::dgr_test
