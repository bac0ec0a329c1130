// SPDX-License-Identifier: MIT
// PointDSC's NonLocalBlock (spec §4): 1×1 Q/K/V projections, attention softmax(β ⊙ QᵀK/√d) whose
// logits are scaled by the spatial compatibility β, a message MLP 128→64→64→128 with BN+ReLU, and
// the residual `feat + message`. Submodule names are the reference's checkpoint keys.
// With GMF (options.gmf().enabled(), spec §3–§4) the block also owns `fusion_layer_2` (a Fusion-2
// with LCPE) and returns `message + Fusion2(F_i, feat)` instead: the identity on feat lives inside
// Fusion-2, as in the reference GMF_PointDSC. With GMF off nothing changes.
#pragma once

#include <torch/torch.h>

#include <array>

#include "gmf/models/gmf/gmf.hpp"
#include "gmf/models/nn/compatibility_graph.hpp"
#include "gmf/models/nn/sparse_attention_function.hpp"

namespace gmf::models {

struct NonLocalBlockOptions {
    explicit NonLocalBlockOptions(int64_t num_channels) : num_channels_(num_channels) {}
    TORCH_ARG(int64_t, num_channels);   // C, feature width (128 in PointDSC, spec §4)
    TORCH_ARG(int64_t, num_heads) = 1;  // the reference uses one head of width C
    TORCH_ARG(GMFOptions, gmf) = {};    // enabled: the block owns a Fusion-2 (fusion_layer_2)
};

// The dense compatibility-weighted attention: q, k, v [B, H, D, N], beta [B, N, N] ->
// message [B, H, D, N] with message_o = Σ_i softmax_i(β_oi · q_o·k_i / √D) v_i. An incompatible
// pair (β = 0) has logit exactly 0, not −∞: it still gets weight exp(0) (spec §4). O(N²) memory;
// tiled_compatibility_attention (tiled_attention.hpp) is the memory-bounded form.
torch::Tensor compatibility_attention(const torch::Tensor& q, const torch::Tensor& k,
                                      const torch::Tensor& v, const torch::Tensor& beta);

class NonLocalBlockImpl : public torch::nn::Cloneable<NonLocalBlockImpl> {
   public:
    explicit NonLocalBlockImpl(const NonLocalBlockOptions& options);

    void reset() override;

    // feat [B, C, N], compatibility β [B, N, N] -> [B, C, N] (the reference's dense form).
    // image_context: F_i [B, M, C_i], required with GMF on and an error without it.
    // extras: the Fusion-2 variants beyond the paper (fusion_layer.hpp), undefined = the paper's.
    torch::Tensor forward(const torch::Tensor& feat, const torch::Tensor& compatibility,
                          const torch::Tensor& image_context = {},
                          const FusionQueryExtras& extras = {});
    // The same with β as a CompatibilityGraph: the tiled, memory-bounded attention (inference
    // only, CPU; see tiled_attention.hpp). Fusion-2 does not depend on β, so GMF works here too.
    torch::Tensor forward(const torch::Tensor& feat, const CompatibilityGraph& compatibility,
                          const torch::Tensor& image_context = {},
                          const FusionQueryExtras& extras = {});
    // The same with β as a SparseCompatibility: the exact sparse attention with autograd
    // (sparse_attention_function.hpp; CPU float32), the training form.
    torch::Tensor forward(const torch::Tensor& feat, const SparseCompatibility& compatibility,
                          const torch::Tensor& image_context = {},
                          const FusionQueryExtras& extras = {});

    // Fusion2(F_i, feat) transposed back: [B, C, N] (GMF only; exposed for tests).
    torch::Tensor fuse_image(const torch::Tensor& feat, const torch::Tensor& image_context,
                             const FusionQueryExtras& extras = {});

    // The attention message before fc_message, [B, C, N] (exposed for GMF and for tests).
    torch::Tensor attention_message(const torch::Tensor& feat, const torch::Tensor& compatibility);
    torch::Tensor attention_message(const torch::Tensor& feat,
                                    const CompatibilityGraph& compatibility);
    torch::Tensor attention_message(const torch::Tensor& feat,
                                    const SparseCompatibility& compatibility);

    NonLocalBlockOptions options;
    torch::nn::Sequential fc_message{nullptr};
    torch::nn::Conv1d projection_q{nullptr};
    torch::nn::Conv1d projection_k{nullptr};
    torch::nn::Conv1d projection_v{nullptr};
    FusionLayer fusion_layer_2{nullptr};  // GMF's Fusion-2; null with GMF off

   private:
    // The block's output from its message: feat + message (plain) or message + Fusion-2 (GMF).
    torch::Tensor combine(const torch::Tensor& feat, const torch::Tensor& message,
                          const torch::Tensor& image_context, const FusionQueryExtras& extras);
    // q, k, v [B, H, D, N] from the 1×1 projections.
    std::array<torch::Tensor, 3> project(const torch::Tensor& feat);
};
TORCH_MODULE(NonLocalBlock);

}  // namespace gmf::models
