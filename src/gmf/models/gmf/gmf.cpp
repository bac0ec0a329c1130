// SPDX-License-Identifier: MIT
#include "gmf/models/gmf/gmf.hpp"

#include <sstream>
#include <string>

#include "gmf/core/error.hpp"
#include "gmf/models/gmf/morton_order.hpp"
#include "gmf/models/gmf/pixel_encoding.hpp"

namespace gmf::models {

namespace {

void require_gmf_option(bool ok, const std::string& field, int64_t value) {
    if (!ok) {
        throw InvalidArgument("GMFOptions." + field + " = " + std::to_string(value) +
                              ": must be positive");
    }
}

std::string gmf_shape_string(const torch::Tensor& t) {
    if (!t.defined()) return "undefined";
    std::ostringstream s;
    s << t.sizes();
    return s.str();
}

void require_gmf_image(const BackboneInput& input, const torch::Tensor& image,
                       const std::string& field, const std::string& who) {
    const auto fail = [&](const std::string& why) {
        throw InvalidArgument(who + ": BackboneInput." + field + " " + why);
    };
    if (!image.defined()) {
        fail(
            "is undefined; GMF needs both images ([B, 3, H, W] in [0, 1]; "
            "models/gmf/image_preprocessing.hpp)");
    }
    if (image.dim() != 4 || image.size(0) != input.batch_size() || image.size(1) != 3) {
        fail("has shape " + gmf_shape_string(image) + ", expected [" +
             std::to_string(input.batch_size()) + ", 3, H, W]");
    }
    if (image.scalar_type() != torch::kFloat32) {
        fail(std::string("has dtype ") + c10::toString(image.scalar_type()) + ", expected float32");
    }
    if (image.device() != input.src.device()) {
        fail("is on " + image.device().str() + ", src on " + input.src.device().str());
    }
    if (!torch::isfinite(image).all().item<bool>()) fail("contains NaN or Inf");
}

void require_gmf_tokens(const BackboneInput& input, const torch::Tensor& tokens,
                        const std::string& field, const std::string& who) {
    const auto fail = [&](const std::string& why) {
        throw InvalidArgument(who + ": BackboneInput." + field + " " + why);
    };
    if (tokens.dim() != 3 || tokens.size(0) != input.batch_size() ||
        tokens.size(2) != ResNet34Layer2Impl::kOutChannels || tokens.size(1) == 0) {
        fail("has shape " + gmf_shape_string(tokens) + ", expected [" +
             std::to_string(input.batch_size()) + ", M, " +
             std::to_string(ResNet34Layer2Impl::kOutChannels) + "] (the image encoder's tokens)");
    }
    if (tokens.scalar_type() != torch::kFloat32) {
        fail(std::string("has dtype ") + c10::toString(tokens.scalar_type()) + ", expected float32");
    }
    if (tokens.device() != input.src.device()) {
        fail("is on " + tokens.device().str() + ", src on " + input.src.device().str());
    }
    if (!torch::isfinite(tokens).all().item<bool>()) fail("contains NaN or Inf");
}

bool has_image_tokens(const BackboneInput& input) {
    return input.src_image_tokens.defined() && input.tgt_image_tokens.defined();
}

}  // namespace

void GMFOptions::validate() const {
    require_gmf_option(image_channels() > 0, "image_channels", image_channels());
    require_gmf_option(heads() > 0, "heads", heads());
    require_gmf_option(dim_head() > 0, "dim_head", dim_head());
    require_gmf_option(pixel_pe_frequencies() > 0, "pixel_pe_frequencies", pixel_pe_frequencies());
    if (morton_lcpe() && !lcpe()) {
        throw InvalidArgument("GMFOptions.morton_lcpe = true: orders LCPE, which is off");
    }
}

FusionLayerOptions fusion1_options(const GMFOptions& gmf) {
    return FusionLayerOptions(gmf.image_channels(), gmf.image_channels())
        .heads(gmf.heads())
        .dim_head(gmf.dim_head())
        .lcpe(false);
}

FusionLayerOptions fusion2_options(const GMFOptions& gmf, int64_t point_channels) {
    return FusionLayerOptions(point_channels, gmf.image_channels())
        .heads(gmf.heads())
        .dim_head(gmf.dim_head())
        .lcpe(gmf.lcpe())
        .pixel_pe_dim(gmf.pixel_pe() ? pixel_encoding_dim(gmf.pixel_pe_frequencies()) : 0);
}

FusionQueryExtras fusion2_extras(const GMFOptions& gmf, const BackboneInput& input,
                                 const std::string& who) {
    FusionQueryExtras e;
    if (!gmf.enabled()) return e;
    if (gmf.morton_lcpe()) {
        const MortonOrder m = morton_order(input.src, input.tgt);
        e.order = m.order;
        e.inverse = m.inverse;
    }
    if (gmf.pixel_pe()) {
        if (!input.src_pixels.defined() || !input.tgt_pixels.defined()) {
            throw InvalidArgument(who + ": BackboneInput." +
                                  (input.src_pixels.defined() ? "tgt_pixels" : "src_pixels") +
                                  " is undefined; the pixel encoding needs each end point's pixel "
                                  "(the views' intrinsics, models/pixel_projection.hpp)");
        }
        e.pixel_encoding =
            pixel_encoding(input.src_pixels, input.tgt_pixels, gmf.pixel_pe_frequencies());
    }
    return e;
}

torch::Tensor fuse_images(ImageEncoderImpl& encoder, FusionLayerImpl* fusion1,
                          const torch::Tensor& src_image, const torch::Tensor& tgt_image) {
    // The shared encoder runs once per image, as the reference does (two forwards, not a batch
    // of 2B: in training mode the BatchNorm statistics are per image set).
    // Source first, as the reference: in training mode the order moves the running statistics.
    if (!fusion1) return encoder.tokens(tgt_image);
    const torch::Tensor src_tokens = encoder.tokens(src_image);
    const torch::Tensor tgt_tokens = encoder.tokens(tgt_image);
    return fusion1->forward(/*queries=*/tgt_tokens, /*context=*/src_tokens);
}

torch::Tensor fuse_images(ImageEncoderImpl& encoder, FusionLayerImpl* fusion1,
                          const BackboneInput& input, const std::string& who) {
    if (!has_image_tokens(input)) {
        return fuse_images(encoder, fusion1, input.src_image, input.tgt_image);
    }
    // Tokens stand in for the encoder's forward; that is exact only when the encoder would not
    // learn from this forward (frozen, or no graph being recorded).
    if (torch::GradMode::is_enabled() && !encoder.options.frozen()) {
        throw InvalidArgument(who + ": BackboneInput.src_image_tokens given to a trainable image "
                                    "encoder; precomputed tokens need a frozen encoder "
                                    "(--freeze-image-encoder) or no autograd");
    }
    if (!fusion1) return input.tgt_image_tokens;
    return fusion1->forward(/*queries=*/input.tgt_image_tokens,
                            /*context=*/input.src_image_tokens);
}

void register_gmf_image_modules(torch::nn::Module& owner, const GMFOptions& gmf,
                                ImageEncoder* encoder, FusionLayer* fusion1) {
    *encoder = nullptr;
    *fusion1 = nullptr;
    if (!gmf.enabled()) return;
    gmf.validate();
    *encoder = owner.register_module(
        "image_encoder", ImageEncoder(ImageEncoderOptions().frozen(gmf.freeze_image_encoder())));
    if (gmf.fusion1()) {
        *fusion1 = owner.register_module("fusion_layer_1", FusionLayer(fusion1_options(gmf)));
    }
}

torch::Tensor gmf_image_context(ImageEncoder& encoder, FusionLayer& fusion1,
                                const torch::Tensor& src_image, const torch::Tensor& tgt_image,
                                const std::string& who, const std::string& options) {
    if (!encoder) {
        throw InvalidArgument(who + "::image_context: GMF is off (" + options + ".gmf)");
    }
    return fuse_images(*encoder, fusion1 ? fusion1.get() : nullptr, src_image, tgt_image);
}

torch::Tensor gmf_image_context(ImageEncoder& encoder, FusionLayer& fusion1,
                                const BackboneInput& input, const std::string& who,
                                const std::string& options) {
    if (!encoder) {
        throw InvalidArgument(who + "::image_context: GMF is off (" + options + ".gmf)");
    }
    return fuse_images(*encoder, fusion1 ? fusion1.get() : nullptr, input, who);
}

torch::Tensor fuse_point_features(FusionLayerImpl& fusion2, const torch::Tensor& features,
                                  const torch::Tensor& image_context,
                                  const FusionQueryExtras& extras) {
    return fusion2.forward(features.permute({0, 2, 1}), image_context, extras).permute({0, 2, 1});
}

void validate_gmf_images(const BackboneInput& input, const std::string& who) {
    if (has_image_tokens(input)) {
        require_gmf_tokens(input, input.src_image_tokens, "src_image_tokens", who);
        require_gmf_tokens(input, input.tgt_image_tokens, "tgt_image_tokens", who);
        return;
    }
    require_gmf_image(input, input.src_image, "src_image", who);
    require_gmf_image(input, input.tgt_image, "tgt_image", who);
}

void xavier_init_fusion_layers(torch::nn::Module& module) {
    torch::NoGradGuard no_grad;
    for (const auto& m : module.modules(/*include_self=*/false)) {
        if (auto* conv = m->as<torch::nn::Conv1d>()) {
            torch::nn::init::xavier_normal_(conv->weight, 1.0);
        } else if (auto* linear = m->as<torch::nn::Linear>()) {
            torch::nn::init::xavier_normal_(linear->weight, 1.0);
        }
    }
}

}  // namespace gmf::models
