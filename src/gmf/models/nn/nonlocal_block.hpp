// SPDX-License-Identifier: MIT
// PointDSC's NonLocalBlock (spec §4): 1×1 Q/K/V projections, attention softmax(β ⊙ QᵀK/√d) whose
// logits are scaled by the spatial compatibility β, a message MLP 128→64→64→128 with BN+ReLU, and
// the residual `feat + message`. Submodule names are the reference's checkpoint keys.
#pragma once

#include <torch/torch.h>

#include <array>

#include "gmf/models/nn/compatibility_graph.hpp"

namespace gmf::models {

struct NonLocalBlockOptions {
    explicit NonLocalBlockOptions(int64_t num_channels) : num_channels_(num_channels) {}
    TORCH_ARG(int64_t, num_channels);   // C, feature width (128 in PointDSC, spec §4)
    TORCH_ARG(int64_t, num_heads) = 1;  // the reference uses one head of width C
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
    torch::Tensor forward(const torch::Tensor& feat, const torch::Tensor& compatibility);
    // The same with β as a CompatibilityGraph: the tiled, memory-bounded attention (inference
    // only, CPU; see tiled_attention.hpp).
    torch::Tensor forward(const torch::Tensor& feat, const CompatibilityGraph& compatibility);

    // The attention message before fc_message, [B, C, N] (exposed for GMF and for tests).
    torch::Tensor attention_message(const torch::Tensor& feat, const torch::Tensor& compatibility);
    torch::Tensor attention_message(const torch::Tensor& feat,
                                    const CompatibilityGraph& compatibility);

    NonLocalBlockOptions options;
    torch::nn::Sequential fc_message{nullptr};
    torch::nn::Conv1d projection_q{nullptr};
    torch::nn::Conv1d projection_k{nullptr};
    torch::nn::Conv1d projection_v{nullptr};

   private:
    // q, k, v [B, H, D, N] from the 1×1 projections.
    std::array<torch::Tensor, 3> project(const torch::Tensor& feat);
};
TORCH_MODULE(NonLocalBlock);

}  // namespace gmf::models
