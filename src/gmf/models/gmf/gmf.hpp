// SPDX-License-Identifier: MIT
// GMF (spec §2–§3) as a switch on a structure backbone: the shared ResNet34 image encoder, Fusion-1
// (target-image tokens query source-image tokens → F_i, once per pair) and, inside the backbone,
// a Fusion-2 with LCPE wherever the backbone fuses (PointDSC: every NonLocal block, output
// `message + Fusion2(F_i, feat)`). With GMF off a backbone builds none of this and computes exactly
// what it did before.
//
//   auto model = PointDSC(PointDSCOptions().gmf(GMFOptions().enabled(true)));
//   load_state_dict(*model, "weights.pt");  // the reference GMF_PointDSC's key names
//   BackboneInput in = BackboneInput::from_points(src, tgt);
//   in.src_image = image_batch({read_color_image(a)});  // [1, 3, 120, 160], [0, 1]
//   in.tgt_image = image_batch({read_color_image(b)});
//   model->infer(in);
#pragma once

#include <torch/torch.h>

#include "gmf/models/backbone.hpp"
#include "gmf/models/gmf/fusion_layer.hpp"
#include "gmf/models/gmf/image_encoder.hpp"
#include "gmf/models/gmf/image_preprocessing.hpp"

namespace gmf::models {

struct GMFOptions {
    void validate() const;                          // throws InvalidArgument naming the field
    TORCH_ARG(bool, enabled) = false;               // off: the plain backbone
    TORCH_ARG(bool, lcpe) = true;                   // LCPE before each Fusion-2 (reference: on)
    // Fusion-1 (reference: on). Off (the paper's "w/o Fusion-1" ablation): no such layer, and
    // F_i is the target image's tokens.
    TORCH_ARG(bool, fusion1) = true;
    TORCH_ARG(bool, freeze_image_encoder) = false;  // reference: trained
    TORCH_ARG(int64_t, image_channels) = ResNet34Layer2Impl::kOutChannels;  // C_i = 128
    TORCH_ARG(int64_t, heads) = 1;                                          // cross_heads
    TORCH_ARG(int64_t, dim_head) = 64;  // cross_dim_head (PointDSC: C/2)
    // Beyond the paper (issue 4 item 6): LCPE over the correspondences in the Morton order of
    // their source points instead of index order (models/gmf/morton_order.hpp), and a sinusoidal
    // encoding of both pixels added to each Fusion-2's queries (models/gmf/pixel_encoding.hpp;
    // the input then needs src_pixels / tgt_pixels). Both off: the paper's layers, same keys.
    TORCH_ARG(bool, morton_lcpe) = false;
    TORCH_ARG(bool, pixel_pe) = false;
    TORCH_ARG(int64_t, pixel_pe_frequencies) = 4;
};

// The per-set inputs of the Fusion-2 variants of `gmf` from the backbone's input: the Morton
// order (morton_lcpe) and the pixel encoding (pixel_pe; InvalidArgument naming the field when the
// pixels are missing). All undefined with both off.
FusionQueryExtras fusion2_extras(const GMFOptions& gmf, const BackboneInput& input,
                                 const std::string& who);

// Fusion-1's options for image tokens of width C_i (no LCPE: the reference's pe = False).
FusionLayerOptions fusion1_options(const GMFOptions& gmf);
// Fusion-2's options: queries of width C_p (the backbone's features), context F_i of width C_i.
FusionLayerOptions fusion2_options(const GMFOptions& gmf, int64_t point_channels);

// F_i = Fusion1(context = tokens(src_image), queries = tokens(tgt_image)): [B, h·w, C_i]. The
// reference's fusion_layer_1(p_tokens, queries_encoder=q_tokens), p = source, q = target.
// fusion1 = nullptr (GMFOptions::fusion1 off): F_i = tokens(tgt_image), the source image unused.
torch::Tensor fuse_images(ImageEncoderImpl& encoder, FusionLayerImpl* fusion1,
                          const torch::Tensor& src_image, const torch::Tensor& tgt_image);

// F_i of a backbone's input: from input.src_image_tokens / tgt_image_tokens when both are
// defined (the encoder then does not run; InvalidArgument when it is trainable and autograd is
// recording, since no gradient would reach it), else from the images as fuse_images.
torch::Tensor fuse_images(ImageEncoderImpl& encoder, FusionLayerImpl* fusion1,
                          const BackboneInput& input, const std::string& who);

// A backbone's shared image modules, registered on `owner` under the reference GMF_PointDSC's
// names `image_encoder` and `fusion_layer_1` (the latter not with the no-Fusion-1 ablation), or
// left null when GMF is off. Validates `gmf` when it is on.
void register_gmf_image_modules(torch::nn::Module& owner, const GMFOptions& gmf,
                                ImageEncoder* encoder, FusionLayer* fusion1);

// F_i from the modules of register_gmf_image_modules; when the encoder is null, InvalidArgument
// "<who>::image_context: GMF is off (<options>.gmf)".
torch::Tensor gmf_image_context(ImageEncoder& encoder, FusionLayer& fusion1,
                                const torch::Tensor& src_image, const torch::Tensor& tgt_image,
                                const std::string& who, const std::string& options);

// The BackboneInput overload of gmf_image_context: precomputed tokens when the input has them.
torch::Tensor gmf_image_context(ImageEncoder& encoder, FusionLayer& fusion1,
                                const BackboneInput& input, const std::string& who,
                                const std::string& options);

// With both image tokens defined: InvalidArgument naming the field unless each is
// [B, M, channels] float32 on src's device and finite. Otherwise:
// Throws InvalidArgument naming the field unless input.src_image and input.tgt_image are
// [B, 3, H, W] float32 (B = the correspondence batch; the two sizes may differ, Fusion-1 takes
// any token counts), on src's device and finite. `who` names the caller in the message.
// Fusion-2 on channel-major point features: F_p [B, C, N] as the queries of `image_context`
// [B, M, C_i] -> [B, C, N] (the backbones' blocks keep F_p channel-major, the layer is token-major).
torch::Tensor fuse_point_features(FusionLayerImpl& fusion2, const torch::Tensor& features,
                                  const torch::Tensor& image_context,
                                  const FusionQueryExtras& extras = {});

void validate_gmf_images(const BackboneInput& input, const std::string& who);

// Reference initialisation of GMF's layers inside `module` (GMF_PointDSC's constructor loop):
// xavier_normal (gain 1) on every Conv1d and Linear weight, biases as PyTorch initialises them.
void xavier_init_fusion_layers(torch::nn::Module& module);

}  // namespace gmf::models
