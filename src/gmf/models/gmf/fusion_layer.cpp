// SPDX-License-Identifier: MIT
#include "gmf/models/gmf/fusion_layer.hpp"

#include <cmath>
#include <sstream>
#include <string>

#include "gmf/core/error.hpp"
#include "gmf/models/gmf/morton_order.hpp"

namespace gmf::models {

namespace nn = torch::nn;

namespace {

void require_fusion_option(bool ok, const std::string& field, int64_t value,
                           const std::string& why) {
    if (!ok) {
        throw InvalidArgument("FusionLayerOptions." + field + " = " + std::to_string(value) + ": " +
                              why);
    }
}

// [B, L, C] with C == channels, else InvalidArgument naming the argument.
void require_tokens(const torch::Tensor& t, int64_t channels, const char* what) {
    if (!t.defined() || t.dim() != 3 || t.size(2) != channels) {
        std::string shape = "undefined";
        if (t.defined()) {
            std::ostringstream s;
            s << t.sizes();
            shape = s.str();
        }
        throw InvalidArgument(std::string("FusionLayer: ") + what + " has shape " + shape +
                              ", expected [B, L, " + std::to_string(channels) + "]");
    }
}

// x + depthwise conv(x) along the token axis: [B, L, C] -> [B, L, C].
torch::Tensor lcpe_branch(nn::Conv1d& conv, const torch::Tensor& t) {
    const torch::Tensor channels_first = t.permute({0, 2, 1});
    return (conv->forward(channels_first) + channels_first).permute({0, 2, 1});
}

// nn::Linear's forward is the C++ frontend's own F::linear: for 3-D input it is matmul, then
// `+= bias`. PyTorch's nn.Linear calls at::linear, which for a contiguous 3-D input with a bias
// is one addmm with the bias as the GEMM's C: with K > the BLAS block (the FF's 512) the partial
// sums are then added to bias + partial instead of 0 + partial, a float32 rounding difference
// of ~1e-6 per layer (measured against the reference fixture). at::linear is the reference.
torch::Tensor reference_linear(const nn::LinearImpl& layer, const torch::Tensor& x) {
    return torch::linear(x, layer.weight, layer.bias);
}

}  // namespace

void FusionLayerOptions::validate() const {
    require_fusion_option(query_dim() > 0, "query_dim", query_dim(), "must be positive");
    require_fusion_option(context_dim() > 0, "context_dim", context_dim(), "must be positive");
    require_fusion_option(heads() > 0, "heads", heads(), "must be positive");
    require_fusion_option(dim_head() > 0, "dim_head", dim_head(), "must be positive");
    require_fusion_option(ff_mult() > 0, "ff_mult", ff_mult(), "must be positive");
    require_fusion_option(pixel_pe_dim() >= 0, "pixel_pe_dim", pixel_pe_dim(), "must be >= 0");
}

// ---- attention ----------------------------------------------------------------------------

FusionAttentionImpl::FusionAttentionImpl(const FusionLayerOptions& options_) : options(options_) {
    reset();
}

void FusionAttentionImpl::reset() {
    const int64_t query_dim = options.query_dim(), context_dim = options.context_dim();
    const int64_t inner = options.heads() * options.dim_head();
    to_q = register_module("to_q", nn::Linear(nn::LinearOptions(query_dim, inner).bias(false)));
    to_kv =
        register_module("to_kv", nn::Linear(nn::LinearOptions(context_dim, 2 * inner).bias(false)));
    // The reference writes Linear(inner, context_dim); the residual `+ x` needs C_q, and the two
    // are equal in every configuration the reference runs (spec §3 writes C_q).
    to_out = register_module("to_out", nn::Linear(nn::LinearOptions(inner, query_dim)));
}

torch::Tensor FusionAttentionImpl::forward(const torch::Tensor& x, const torch::Tensor& context) {
    const int64_t heads = options.heads(), dim_head = options.dim_head();
    const int64_t b = x.size(0);
    const int64_t n = x.size(1);
    const int64_t m = context.size(1);
    const auto kv = reference_linear(*to_kv, context).chunk(2, -1);
    // 'b n (h d) -> (b h) n d', as the reference's einops rearrange.
    const auto split_heads = [&](const torch::Tensor& t, int64_t len) {
        return t.reshape({b, len, heads, dim_head})
            .permute({0, 2, 1, 3})
            .reshape({b * heads, len, dim_head});
    };
    const torch::Tensor q = split_heads(reference_linear(*to_q, x), n);
    const torch::Tensor k = split_heads(kv[0], m);
    const torch::Tensor v = split_heads(kv[1], m);
    // The reference's einsums and scale placement (sim = qkᵀ · d^-½), so the GEMMs match.
    const double scale = 1.0 / std::sqrt(static_cast<double>(dim_head));
    const torch::Tensor sim = torch::einsum("bid,bjd->bij", {q, k}) * scale;
    const torch::Tensor attn = sim.softmax(-1);
    const torch::Tensor out = torch::einsum("bij,bjd->bid", {attn, v});
    return reference_linear(*to_out, out.reshape({b, heads, n, dim_head})
                                         .permute({0, 2, 1, 3})
                                         .reshape({b, n, heads * dim_head}));
}

// ---- feed-forward -------------------------------------------------------------------------

torch::Tensor GEGLUImpl::forward(const torch::Tensor& x) {
    const auto halves = x.chunk(2, -1);
    return halves[0] * torch::gelu(halves[1]);  // approximate = "none": the erf form, as F.gelu
}

FusionFeedForwardImpl::FusionFeedForwardImpl(const FusionLayerOptions& options_)
    : options(options_) {
    reset();
}

void FusionFeedForwardImpl::reset() {
    const int64_t dim = options.query_dim(), mult = options.ff_mult();
    net = register_module("net", nn::Sequential(nn::Linear(dim, dim * mult * 2), GEGLU(),
                                                nn::Linear(dim * mult, dim)));
}

torch::Tensor FusionFeedForwardImpl::forward(const torch::Tensor& x) {
    // net's layers called one by one, so that the Linears run as at::linear (reference_linear).
    const torch::Tensor h = reference_linear(*net->ptr<nn::LinearImpl>(0), x);
    return reference_linear(*net->ptr<nn::LinearImpl>(2), net->ptr<GEGLUImpl>(1)->forward(h));
}

// ---- pre-norm wrappers --------------------------------------------------------------------

PreNormAttentionImpl::PreNormAttentionImpl(const FusionLayerOptions& options_) : options(options_) {
    reset();
}

void PreNormAttentionImpl::reset() {
    // The reference's PreNorm assigns fn, norm, norm_context in this order (= state_dict order).
    fn = register_module("fn", FusionAttention(options));
    norm = register_module("norm", nn::LayerNorm(nn::LayerNormOptions({options.query_dim()})));
    norm_context = register_module("norm_context",
                                   nn::LayerNorm(nn::LayerNormOptions({options.context_dim()})));
}

torch::Tensor PreNormAttentionImpl::forward(const torch::Tensor& x, const torch::Tensor& context,
                                            const torch::Tensor& query_offset) {
    torch::Tensor q = norm->forward(x);
    if (query_offset.defined()) q = q + query_offset;
    return fn->forward(q, norm_context->forward(context));
}

PreNormFeedForwardImpl::PreNormFeedForwardImpl(const FusionLayerOptions& options_)
    : options(options_) {
    reset();
}

void PreNormFeedForwardImpl::reset() {
    fn = register_module("fn", FusionFeedForward(options));
    norm = register_module("norm", nn::LayerNorm(nn::LayerNormOptions({options.query_dim()})));
}

torch::Tensor PreNormFeedForwardImpl::forward(const torch::Tensor& x) {
    return fn->forward(norm->forward(x));
}

// ---- LCPE ---------------------------------------------------------------------------------

LCPEImpl::LCPEImpl(const FusionLayerOptions& options_, int64_t kernel_size_)
    : options(options_), kernel_size(kernel_size_) {
    reset();
}

void LCPEImpl::reset() {
    if (kernel_size <= 0 || kernel_size % 2 == 0) {
        throw InvalidArgument("LCPE: kernel_size = " + std::to_string(kernel_size) +
                              ": must be odd and positive (padding k/2 keeps the length)");
    }
    const auto depthwise = [this](int64_t c) {
        return nn::Conv1d(
            nn::Conv1dOptions(c, c, kernel_size).stride(1).padding(kernel_size / 2).groups(c));
    };
    proj_q = register_module("proj_q", depthwise(options.query_dim()));
    proj_content = register_module("proj_content", depthwise(options.context_dim()));
}

torch::Tensor LCPEImpl::encode_query(const torch::Tensor& q) { return lcpe_branch(proj_q, q); }

torch::Tensor LCPEImpl::encode_query(const torch::Tensor& q, const torch::Tensor& order,
                                    const torch::Tensor& inverse) {
    if (!order.defined()) return encode_query(q);
    if (!inverse.defined() || order.dim() != 2 || order.size(0) != q.size(0) ||
        order.size(1) != q.size(1) || inverse.sizes() != order.sizes()) {
        throw InvalidArgument("LCPE: the query order must be [B, N] with its inverse");
    }
    return permute_tokens(lcpe_branch(proj_q, permute_tokens(q, order)), inverse);
}

torch::Tensor LCPEImpl::encode_context(const torch::Tensor& context) {
    return lcpe_branch(proj_content, context);
}

// ---- the fusion layer ---------------------------------------------------------------------

FusionLayerImpl::FusionLayerImpl(const FusionLayerOptions& options_) : options(options_) {
    reset();
}

void FusionLayerImpl::reset() {
    options.validate();
    cpe = nullptr;
    if (options.lcpe()) {
        cpe = register_module("cpe", LCPE(options));
    }
    cross_attend_blocks = register_module("cross_attend_blocks", nn::ModuleList());
    cross_attend_blocks->push_back(PreNormAttention(options));
    cross_attend_blocks->push_back(PreNormFeedForward(options));
    // After the reference's modules, so their state_dict order is unchanged.
    pixel_pe = nullptr;
    if (options.pixel_pe_dim() > 0) {
        pixel_pe = register_module("pixel_pe",
                                   nn::Linear(nn::LinearOptions(options.pixel_pe_dim(),
                                                                options.query_dim())));
    }
}

PreNormAttentionImpl& FusionLayerImpl::cross_attn() {
    return *cross_attend_blocks->ptr<PreNormAttentionImpl>(0);
}

PreNormFeedForwardImpl& FusionLayerImpl::cross_ff() {
    return *cross_attend_blocks->ptr<PreNormFeedForwardImpl>(1);
}

void FusionLayerImpl::start_as_identity() {
    torch::NoGradGuard no_grad;
    const auto zero = [](const auto& layer) {
        layer->weight.zero_();
        if (layer->bias.defined()) layer->bias.zero_();
    };
    if (cpe) zero(cpe->proj_q);
    zero(cross_attn().fn->to_out);
    zero(cross_ff().fn->net->ptr<nn::LinearImpl>(2));
}

torch::Tensor FusionLayerImpl::forward(const torch::Tensor& queries, const torch::Tensor& context,
                                       const FusionQueryExtras& extras) {
    require_tokens(queries, options.query_dim(), "queries");
    require_tokens(context, options.context_dim(), "context");
    if (queries.size(0) != context.size(0)) {
        throw InvalidArgument("FusionLayer: queries have batch " + std::to_string(queries.size(0)) +
                              ", context " + std::to_string(context.size(0)));
    }
    if (extras.order.defined() && !cpe) {
        throw InvalidArgument("FusionLayer: a query order was given, but the layer has no LCPE");
    }
    torch::Tensor offset;
    if (extras.pixel_encoding.defined() != static_cast<bool>(pixel_pe)) {
        throw InvalidArgument(pixel_pe ? "FusionLayer: built with pixel_pe and given no pixel "
                                         "encoding (BackboneInput src_pixels / tgt_pixels)"
                                       : "FusionLayer: a pixel encoding was given, but the layer "
                                         "has no pixel_pe (FusionLayerOptions.pixel_pe_dim)");
    }
    if (pixel_pe) {
        const torch::Tensor& e = extras.pixel_encoding;
        if (e.dim() != 3 || e.size(0) != queries.size(0) || e.size(1) != queries.size(1) ||
            e.size(2) != options.pixel_pe_dim()) {
            throw InvalidArgument("FusionLayer: the pixel encoding must be [B, N, " +
                                  std::to_string(options.pixel_pe_dim()) + "]");
        }
        offset = reference_linear(*pixel_pe, e);
    }
    torch::Tensor x = queries;
    torch::Tensor ctx = context;
    if (cpe) {
        // The residuals below start from the position-encoded x, as in the reference.
        x = cpe->encode_query(x, extras.order, extras.inverse);
        ctx = cpe->encode_context(ctx);
    }
    x = cross_attn().forward(x, ctx, offset) + x;
    x = cross_ff().forward(x) + x;
    return x;
}

}  // namespace gmf::models
