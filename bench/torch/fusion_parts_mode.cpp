// SPDX-License-Identifier: MIT
// --fusion-parts[=SIZES]: where one Fusion-2 layer's time goes (issue 20 item 1). GMF-PointDSC's
// layer (C_q = C_i = 128, one head of 64, GEGLU ×4, LCPE) is run on N queries and the 300 tokens
// of a 160×120 view, whole and part by part: LCPE, the attention with its LayerNorms, the
// feed-forward's two GEMMs and its GEGLU, each timed on the input it gets in the layer. The
// feed-forward's GEMMs are also timed in bfloat16 (issue 20 item 2), with their error against
// float32. Inference (no autograd), wall ms, medians.
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <vector>

#include "gmf/models/gmf/fusion_layer.hpp"
#include "modes.hpp"

namespace gmf::bench {

using namespace gmf::models;

namespace {

template <class Run>
double median_wall_ms(Run&& run, int repetitions) {
    run();  // warm-up: first-touch allocations and oneDNN's kernel choice
    std::vector<double> ms;
    for (int r = 0; r < repetitions; ++r) {
        const auto t0 = std::chrono::steady_clock::now();
        run();
        ms.push_back(
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                .count());
    }
    std::sort(ms.begin(), ms.end());
    return ms[ms.size() / 2];
}

double relative_error(const torch::Tensor& actual, const torch::Tensor& expected) {
    return ((actual - expected).abs().max() / expected.abs().max()).item<double>();
}

}  // namespace

int run_fusion_parts(const std::vector<int64_t>& sizes, int repetitions) {
    torch::NoGradGuard no_grad;
    torch::manual_seed(0);
    FusionLayer layer(FusionLayerOptions(128, 128).lcpe(true));
    layer->eval();
    PreNormAttentionImpl& attention = layer->cross_attn();
    PreNormFeedForwardImpl& ff = layer->cross_ff();
    auto& ff1 = *ff.fn->net->ptr<torch::nn::LinearImpl>(0);
    auto& geglu = *ff.fn->net->ptr<GEGLUImpl>(1);
    auto& ff2 = *ff.fn->net->ptr<torch::nn::LinearImpl>(2);
    const torch::Tensor tokens = torch::randn({1, 300, 128});  // a 160×120 view at stride 8
    std::printf("| N | layer | LCPE | attention + norms | FF norm | FF GEMM 1 | GEGLU | FF GEMM 2 "
                "| bf16 GEMM 1 | bf16 GEMM 2 | bf16 error (GEMM 1, 2) |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
    for (const int64_t n : sizes) {
        const torch::Tensor x = torch::randn({1, n, 128});
        const torch::Tensor normed = ff.norm->forward(x);
        const torch::Tensor hidden = torch::linear(normed, ff1.weight, ff1.bias);
        const torch::Tensor gated = geglu.forward(hidden);
        const double t_layer = median_wall_ms([&] { layer->forward(x, tokens); }, repetitions);
        const double t_lcpe = median_wall_ms(
            [&] { layer->cpe->encode_query(x), layer->cpe->encode_context(tokens); }, repetitions);
        const double t_attention =
            median_wall_ms([&] { attention.forward(x, tokens); }, repetitions);
        const double t_norm = median_wall_ms([&] { ff.norm->forward(x); }, repetitions);
        const double t_ff1 =
            median_wall_ms([&] { torch::linear(normed, ff1.weight, ff1.bias); }, repetitions);
        const double t_geglu = median_wall_ms([&] { geglu.forward(hidden); }, repetitions);
        const double t_ff2 =
            median_wall_ms([&] { torch::linear(gated, ff2.weight, ff2.bias); }, repetitions);
        // bfloat16 GEMMs, the conversions of their inputs and outputs included.
        const torch::Tensor w1 = ff1.weight.to(torch::kBFloat16),
                            b1 = ff1.bias.to(torch::kBFloat16);
        const torch::Tensor w2 = ff2.weight.to(torch::kBFloat16),
                            b2 = ff2.bias.to(torch::kBFloat16);
        const auto bf16_gemm = [](const torch::Tensor& in, const torch::Tensor& w,
                                  const torch::Tensor& b) {
            return torch::linear(in.to(torch::kBFloat16), w, b).to(torch::kFloat32);
        };
        const double t_ff1_bf16 = median_wall_ms([&] { bf16_gemm(normed, w1, b1); }, repetitions);
        const double t_ff2_bf16 = median_wall_ms([&] { bf16_gemm(gated, w2, b2); }, repetitions);
        const double e1 = relative_error(bf16_gemm(normed, w1, b1), hidden);
        const double e2 =
            relative_error(bf16_gemm(gated, w2, b2), torch::linear(gated, ff2.weight, ff2.bias));
        std::printf("| %lld | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | "
                    "%.1e, %.1e |\n",
                    static_cast<long long>(n), t_layer, t_lcpe, t_attention, t_norm, t_ff1,
                    t_geglu, t_ff2, t_ff1_bf16, t_ff2_bf16, e1, e2);
    }
    return 0;
}

}  // namespace gmf::bench
