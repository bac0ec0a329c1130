// SPDX-License-Identifier: MIT
#include "gmf/models/nn/nonlocal_block.hpp"

#include <cmath>

#include "gmf/core/error.hpp"
#include "gmf/models/nn/tiled_attention.hpp"

namespace gmf::models {

namespace nn = torch::nn;

torch::Tensor compatibility_attention(const torch::Tensor& q, const torch::Tensor& k,
                                      const torch::Tensor& v, const torch::Tensor& beta) {
    const double scale = std::sqrt(static_cast<double>(q.size(2)));
    // The same contractions as the reference's einsums, so the GEMMs see the same layouts.
    const torch::Tensor logits = torch::einsum("bhco,bhci->bhoi", {q, k}) / scale;  // [B,H,N,N]
    const torch::Tensor weight = torch::softmax(beta.unsqueeze(1) * logits, -1);
    return torch::einsum("bhoi,bhci->bhco", {weight, v});
}

NonLocalBlockImpl::NonLocalBlockImpl(const NonLocalBlockOptions& options_) : options(options_) {
    reset();
}

void NonLocalBlockImpl::reset() {
    const int64_t c = options.num_channels();
    require(c > 0 && c % 2 == 0, "NonLocalBlockOptions.num_channels = ", c,
            ": must be positive and even");
    require(options.num_heads() > 0 && c % options.num_heads() == 0,
            "NonLocalBlockOptions.num_heads = ", options.num_heads(),
            ": must be positive and divide num_channels = ", c);
    // Registration order = the reference's state_dict order.
    fc_message =
        register_module("fc_message", nn::Sequential(nn::Conv1d(nn::Conv1dOptions(c, c / 2, 1)),
                                                     nn::BatchNorm1d(c / 2), nn::ReLU(),
                                                     nn::Conv1d(nn::Conv1dOptions(c / 2, c / 2, 1)),
                                                     nn::BatchNorm1d(c / 2), nn::ReLU(),
                                                     nn::Conv1d(nn::Conv1dOptions(c / 2, c, 1))));
    projection_q = register_module("projection_q", nn::Conv1d(nn::Conv1dOptions(c, c, 1)));
    projection_k = register_module("projection_k", nn::Conv1d(nn::Conv1dOptions(c, c, 1)));
    projection_v = register_module("projection_v", nn::Conv1d(nn::Conv1dOptions(c, c, 1)));
    fusion_layer_2 = nullptr;
    if (options.gmf().enabled()) {
        options.gmf().validate();
        fusion_layer_2 =
            register_module("fusion_layer_2", FusionLayer(fusion2_options(options.gmf(), c)));
    }
}

std::array<torch::Tensor, 3> NonLocalBlockImpl::project(const torch::Tensor& feat) {
    const int64_t b = feat.size(0);
    const int64_t n = feat.size(2);
    const int64_t h = options.num_heads();
    const int64_t d = options.num_channels() / h;
    return {projection_q->forward(feat).view({b, h, d, n}),
            projection_k->forward(feat).view({b, h, d, n}),
            projection_v->forward(feat).view({b, h, d, n})};
}

torch::Tensor NonLocalBlockImpl::attention_message(const torch::Tensor& feat,
                                                   const torch::Tensor& compatibility) {
    const auto [q, k, v] = project(feat);
    return compatibility_attention(q, k, v, compatibility)
        .reshape({feat.size(0), -1, feat.size(2)});
}

torch::Tensor NonLocalBlockImpl::attention_message(const torch::Tensor& feat,
                                                   const CompatibilityGraph& compatibility) {
    const auto [q, k, v] = project(feat);
    return tiled_compatibility_attention(q, k, v, compatibility)
        .reshape({feat.size(0), -1, feat.size(2)});
}

torch::Tensor NonLocalBlockImpl::attention_message(const torch::Tensor& feat,
                                                   const SparseCompatibility& compatibility) {
    const auto [q, k, v] = project(feat);
    return sparse_compatibility_attention(q, k, v, compatibility)
        .reshape({feat.size(0), -1, feat.size(2)});
}

torch::Tensor NonLocalBlockImpl::fuse_image(const torch::Tensor& feat,
                                            const torch::Tensor& image_context,
                                            const FusionQueryExtras& extras) {
    if (!fusion_layer_2) {
        throw InvalidArgument("NonLocalBlock::fuse_image: GMF is off for this block");
    }
    return fuse_point_features(*fusion_layer_2, feat, image_context, extras);
}

torch::Tensor NonLocalBlockImpl::combine(const torch::Tensor& feat, const torch::Tensor& message,
                                         const torch::Tensor& image_context,
                                         const FusionQueryExtras& extras) {
    if (!fusion_layer_2) {
        if (image_context.defined()) {
            throw InvalidArgument("NonLocalBlock: an image context was given, but GMF is off");
        }
        return feat + fc_message->forward(message);
    }
    if (!image_context.defined()) {
        throw InvalidArgument(
            "NonLocalBlock: GMF is on and needs the image context F_i [B, M, C_i]");
    }
    return fc_message->forward(message) + fuse_image(feat, image_context, extras);
}

torch::Tensor NonLocalBlockImpl::forward(const torch::Tensor& feat,
                                         const torch::Tensor& compatibility,
                                         const torch::Tensor& image_context,
                                         const FusionQueryExtras& extras) {
    return combine(feat, attention_message(feat, compatibility), image_context, extras);
}

torch::Tensor NonLocalBlockImpl::forward(const torch::Tensor& feat,
                                         const CompatibilityGraph& compatibility,
                                         const torch::Tensor& image_context,
                                         const FusionQueryExtras& extras) {
    return combine(feat, attention_message(feat, compatibility), image_context, extras);
}

torch::Tensor NonLocalBlockImpl::forward(const torch::Tensor& feat,
                                         const SparseCompatibility& compatibility,
                                         const torch::Tensor& image_context,
                                         const FusionQueryExtras& extras) {
    return combine(feat, attention_message(feat, compatibility), image_context, extras);
}

}  // namespace gmf::models
