// SPDX-License-Identifier: MIT
#include "gmf/models/backbones/pointcn.hpp"

#include <string>

#include "gmf/core/error.hpp"

namespace gmf::models {

namespace nn = torch::nn;

PointCNOptions PointCNOptions::from_config(const BackboneConfig& config) {
    config.validate();
    PointCNOptions o;
    o.in_dim(config.in_dim).num_layers(config.num_layers).num_channels(config.num_channels);
    o.solver().inlier_threshold = config.inlier_threshold;
    o.gmf().enabled(config.gmf).fusion1(config.gmf_fusion1).lcpe(config.gmf_lcpe);
    o.gmf().morton_lcpe(config.gmf_lcpe_order == LCPEOrder::kMorton).pixel_pe(config.gmf_pixel_pe);
    o.texture(config.texture_concat);
    return o;
}

PointCNImpl::PointCNImpl(const PointCNOptions& options_) : options(options_) { reset(); }

void PointCNImpl::reset() {
    const int64_t c = options.num_channels();
    require(options.in_dim() > 0, "PointCNOptions.in_dim = ", options.in_dim(),
            ": must be positive");
    require(options.num_layers() > 0, "PointCNOptions.num_layers = ", options.num_layers(),
            ": must be positive");
    require(c > 0, "PointCNOptions.num_channels = ", c, ": must be positive");
    options.solver().validate();
    layer0 = register_module("layer0",
                             nn::Conv1d(nn::Conv1dOptions(
                                 texture_input_dim(options.in_dim(), options.texture()), c, 1)));
    const GMFOptions& gmf = options.gmf();
    register_gmf_image_modules(*this, gmf, &image_encoder, &fusion_layer_1);
    texture = nullptr;
    if (options.texture() == TextureConcat::kFeatures) {
        texture = register_module("texture", TextureFeatures(c));
    }
    blocks = register_module("blocks", nn::ModuleDict());
    for (int64_t i = 0; i < options.num_layers(); ++i) {
        nn::Sequential block(nn::Conv1d(nn::Conv1dOptions(c, c, 1)));
        // Context normalisation: each channel of each set over its N correspondences. Kept as
        // an identity slot when off, so the BN index (checkpoint key) does not move.
        if (options.context_norm()) {
            block->push_back(nn::InstanceNorm1d(nn::InstanceNorm1dOptions(c)));
        } else {
            block->push_back(nn::Identity());
        }
        block->push_back(nn::BatchNorm1d(c));
        block->push_back(nn::ReLU());
        blocks->update({{"PointCN_layer_" + std::to_string(i), block.ptr()}});
        if (gmf.enabled()) {
            blocks->update({{"fusion_layer_2_" + std::to_string(i),
                             FusionLayer(fusion2_options(gmf, c)).ptr()}});
        }
    }
    link_blocks();
    classification = register_module(
        "classification", nn::Sequential(nn::Conv1d(nn::Conv1dOptions(c, 32, 1)), nn::ReLU(),
                                         nn::Conv1d(nn::Conv1dOptions(32, 32, 1)), nn::ReLU(),
                                         nn::Conv1d(nn::Conv1dOptions(32, 1, 1))));
    reset_parameters();
}

void PointCNImpl::link_blocks() {
    pointcn.clear();
    fusion_layer_2.clear();
    for (int64_t i = 0; i < options.num_layers(); ++i) {
        const std::string n = std::to_string(i);
        pointcn.emplace_back(
            std::dynamic_pointer_cast<nn::SequentialImpl>((*blocks)["PointCN_layer_" + n]));
        if (options.gmf().enabled()) {
            fusion_layer_2.emplace_back(
                std::dynamic_pointer_cast<FusionLayerImpl>((*blocks)["fusion_layer_2_" + n]));
        }
    }
}

std::shared_ptr<nn::Module> PointCNImpl::clone(const torch::optional<torch::Device>& device) const {
    auto copy = std::dynamic_pointer_cast<PointCNImpl>(Cloneable::clone(device));
    copy->link_blocks();
    return copy;
}

void PointCNImpl::reset_parameters() {
    torch::NoGradGuard no_grad;
    for (const auto& m : modules(/*include_self=*/false)) {
        if (auto* conv = m->as<nn::Conv1d>()) {
            nn::init::xavier_normal_(conv->weight, 1.0);
        } else if (auto* bn = m->as<nn::BatchNorm1d>()) {
            nn::init::ones_(bn->weight);
            nn::init::zeros_(bn->bias);
        }
    }
    // GMF's layers as the reference's constructor loop (xavier_normal on every Conv1d and Linear).
    // LCPE's Conv1d weights were drawn by the loop above already and are drawn again: the same
    // distribution, and the fusion layers' init stays the one function the other backbones use.
    if (fusion_layer_1) xavier_init_fusion_layers(*fusion_layer_1);
    for (auto& f : fusion_layer_2) xavier_init_fusion_layers(*f);
}

torch::Tensor PointCNImpl::image_context(const torch::Tensor& src_image,
                                         const torch::Tensor& tgt_image) {
    return gmf_image_context(image_encoder, fusion_layer_1, src_image, tgt_image, "PointCN",
                             "PointCNOptions");
}

torch::Tensor PointCNImpl::image_context(const BackboneInput& input) {
    return gmf_image_context(image_encoder, fusion_layer_1, input, "PointCN", "PointCNOptions");
}

BackboneOutput PointCNImpl::forward(const BackboneInput& input) {
    input.validate(options.in_dim(), layer0->weight.device(), "PointCN");
    torch::Tensor image_feat;  // F_i, once per forward, shared by every block's Fusion-2
    FusionQueryExtras extras;
    if (options.gmf().enabled()) {
        validate_gmf_images(input, "PointCN (GMF)");
        image_feat = image_context(input);
        extras = fusion2_extras(options.gmf(), input, "PointCN (GMF)");
    }
    validate_texture_input(input, options.texture(),
                           "PointCN (texture " + name_of(options.texture()) + ")");
    torch::Tensor feat = layer0->forward(texture_corr(input, options.texture()).permute({0, 2, 1}));
    if (texture) feat = texture->fuse(feat, texture->sample(input));
    for (size_t i = 0; i < pointcn.size(); ++i) {
        feat = pointcn[i]->forward(feat);
        if (image_feat.defined()) {
            // Fusion-2 keeps the identity on feat inside (its residuals): F_p + image message.
            feat = fuse_point_features(*fusion_layer_2[i], feat, image_feat, extras);
        }
    }
    BackboneOutput out;
    out.features = feat;
    out.logits = classification->forward(feat).squeeze(1);
    return out;
}

BackboneOutput PointCNImpl::infer(const BackboneInput& input) {
    BackboneOutput out = forward(input);
    solve_weighted_svd(input, options.solver(), &out);
    return out;
}

}  // namespace gmf::models
