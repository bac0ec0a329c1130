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
    return fusion1->forward(/*context=*/src_tokens, /*queries=*/tgt_tokens);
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

void validate_gmf_images(const BackboneInput& input, const std::string& who) {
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
