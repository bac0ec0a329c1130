// SPDX-License-Identifier: MIT
// GMF's fusion layer (spec §3), used as Fusion-1 (target-image tokens query source-image tokens)
// and as Fusion-2 (correspondence features query the fused image tokens F_i, with LCPE):
//
//   x, ctx  = LCPE(x, ctx)                          (Fusion-2 only: x + dwconv3(x), per input)
//   x       = x + to_out(softmax(to_q(LN(x)) · to_kv(LN_c(ctx))_kᵀ · d^-½) · to_kv(...)_v)
//   x       = x + Linear(4C, C)(a · gelu(g)),  (a, g) = Linear(C, 8C)(LN(x))   (GEGLU)
//
// Submodule names follow the reference (XiaoshuiHuang/GMF, GMF_PointDSC/models/fusion_layer.py at
// 72e51f7), so its state_dict loads by name: cpe.proj_q, cpe.proj_content,
// cross_attend_blocks.0.{fn.to_q, fn.to_kv, fn.to_out, norm, norm_context},
// cross_attend_blocks.1.{fn.net.0, fn.net.2, norm}. The reference's optional latent
// self-attention stack (`depth`) is 0 in every GMF configuration and is not built.
#pragma once

#include <torch/torch.h>

namespace gmf::models {

struct FusionLayerOptions {
    FusionLayerOptions(int64_t query_dim, int64_t context_dim)
        : query_dim_(query_dim), context_dim_(context_dim) {}
    void validate() const;              // throws InvalidArgument naming the field
    TORCH_ARG(int64_t, query_dim);      // C_q: the reference's latent_dim (F_p width, 128)
    TORCH_ARG(int64_t, context_dim);    // C_c: the reference's dim (image channels, 128)
    TORCH_ARG(int64_t, heads) = 1;      // cross_heads (the paper: 1)
    TORCH_ARG(int64_t, dim_head) = 64;  // cross_dim_head (PointDSC: C/2 = 64; DGR: 128)
    TORCH_ARG(int64_t, ff_mult) = 4;    // GEGLU width: Linear(C, 2·mult·C) → Linear(mult·C, C)
    TORCH_ARG(bool, lcpe) = false;      // the reference's `pe`: LCPE before the attention
    // Beyond the paper (models/gmf/pixel_encoding.hpp): > 0 builds `pixel_pe` = Linear(this,
    // query_dim), whose output is added to the attention's normalised queries. 0: not built.
    TORCH_ARG(int64_t, pixel_pe_dim) = 0;
};

// Per-query inputs of a Fusion-2 beyond the paper; all undefined = the paper's layer.
struct FusionQueryExtras {
    torch::Tensor pixel_encoding;  // [B, N, pixel_pe_dim]: needs options.pixel_pe_dim
    // LCPE's order over the queries (models/gmf/morton_order.hpp): the convolution runs over
    // queries gathered by `order` and is put back with `inverse`. Undefined: index order.
    torch::Tensor order;    // [B, N] int64
    torch::Tensor inverse;  // [B, N] int64
};

// The parts of a fusion layer each take the layer's options and read what they need of them.

// Multi-head cross-attention without biases on q/kv (reference `Attention`): query_dim,
// context_dim, heads, dim_head.
class FusionAttentionImpl : public torch::nn::Cloneable<FusionAttentionImpl> {
   public:
    explicit FusionAttentionImpl(const FusionLayerOptions& options);
    void reset() override;
    // x [B, N, C_q] (normalised), context [B, M, C_c] (normalised) -> [B, N, C_q].
    torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& context);

    FusionLayerOptions options;
    torch::nn::Linear to_q{nullptr};
    torch::nn::Linear to_kv{nullptr};
    torch::nn::Linear to_out{nullptr};
};
TORCH_MODULE(FusionAttention);

// a · gelu(g) with (a, g) the two halves of the last axis (exact erf GELU, as F.gelu).
class GEGLUImpl : public torch::nn::Cloneable<GEGLUImpl> {
   public:
    void reset() override {}
    torch::Tensor forward(const torch::Tensor& x);
};
TORCH_MODULE(GEGLU);

// Reference `FeedForward`: net = [Linear(C, 2·mult·C), GEGLU, Linear(mult·C, C)], C = query_dim,
// mult = ff_mult.
class FusionFeedForwardImpl : public torch::nn::Cloneable<FusionFeedForwardImpl> {
   public:
    explicit FusionFeedForwardImpl(const FusionLayerOptions& options);
    void reset() override;
    torch::Tensor forward(const torch::Tensor& x);

    FusionLayerOptions options;
    torch::nn::Sequential net{nullptr};
};
TORCH_MODULE(FusionFeedForward);

// Reference `PreNorm(Attention, context_dim)`: fn(norm(x), norm_context(context)).
class PreNormAttentionImpl : public torch::nn::Cloneable<PreNormAttentionImpl> {
   public:
    explicit PreNormAttentionImpl(const FusionLayerOptions& options);
    void reset() override;
    // query_offset, when defined, [B, N, C_q], is added to norm(x) (the pixel encoding).
    torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& context,
                          const torch::Tensor& query_offset = {});

    FusionLayerOptions options;
    FusionAttention fn{nullptr};
    torch::nn::LayerNorm norm{nullptr};
    torch::nn::LayerNorm norm_context{nullptr};
};
TORCH_MODULE(PreNormAttention);

// Reference `PreNorm(FeedForward)`: fn(norm(x)).
class PreNormFeedForwardImpl : public torch::nn::Cloneable<PreNormFeedForwardImpl> {
   public:
    explicit PreNormFeedForwardImpl(const FusionLayerOptions& options);
    void reset() override;
    torch::Tensor forward(const torch::Tensor& x);

    FusionLayerOptions options;
    FusionFeedForward fn{nullptr};
    torch::nn::LayerNorm norm{nullptr};
};
TORCH_MODULE(PreNormFeedForward);

// LCPE (reference `ConvPosEnc`): depthwise Conv1d(k = 3, padding 1, bias) + residual along the
// token axis, with separate weights for the queries (proj_q) and the context (proj_content). The
// "neighbourhood" is index order: correspondence order for F_p, raster order for image tokens.
// Widths query_dim and context_dim; the kernel is the reference's 3.
class LCPEImpl : public torch::nn::Cloneable<LCPEImpl> {
   public:
    explicit LCPEImpl(const FusionLayerOptions& options, int64_t kernel_size = 3);
    void reset() override;
    // One branch: t [B, L, C] -> t + conv(t) [B, L, C].
    torch::Tensor encode_query(const torch::Tensor& q);
    // The query branch in another token order: q gathered by `order`, convolved, put back by
    // `inverse` (models/gmf/morton_order.hpp). Undefined order: encode_query(q).
    torch::Tensor encode_query(const torch::Tensor& q, const torch::Tensor& order,
                               const torch::Tensor& inverse);
    torch::Tensor encode_context(const torch::Tensor& context);

    FusionLayerOptions options;
    int64_t kernel_size;
    torch::nn::Conv1d proj_q{nullptr};
    torch::nn::Conv1d proj_content{nullptr};
};
TORCH_MODULE(LCPE);

class FusionLayerImpl : public torch::nn::Cloneable<FusionLayerImpl> {
   public:
    explicit FusionLayerImpl(const FusionLayerOptions& options);
    void reset() override;

    // queries [B, N, C_q] (the reference's `queries_encoder`), context [B, M, C_c] (its `data`)
    // -> [B, N, C_q]. (x, context), as the attention's own forward; the reference's call is
    // fusion_layer(data, queries_encoder=x).
    torch::Tensor forward(const torch::Tensor& queries, const torch::Tensor& context,
                          const FusionQueryExtras& extras = {});

    // cross_attend_blocks[0] and [1], looked up in the list: clone() replaces a ModuleList's
    // elements with new objects, so a separate holder would go stale.
    PreNormAttentionImpl& cross_attn();
    PreNormFeedForwardImpl& cross_ff();

    // Zeroes the last map of each residual branch (LCPE's query convolution, the attention's
    // to_out, the feed-forward's second Linear), so that forward() returns its queries exactly.
    // For a GMF model started from a plain one's weights (training/init_weights.hpp).
    void start_as_identity();

    FusionLayerOptions options;
    LCPE cpe{nullptr};  // null unless options.lcpe()
    torch::nn::ModuleList cross_attend_blocks{nullptr};
    torch::nn::Linear pixel_pe{nullptr};  // null unless options.pixel_pe_dim() > 0
};
TORCH_MODULE(FusionLayer);

}  // namespace gmf::models
