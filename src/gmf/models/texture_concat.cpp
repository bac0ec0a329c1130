// SPDX-License-Identifier: MIT
#include "gmf/models/texture_concat.hpp"

#include "gmf/core/error.hpp"
#include "gmf/models/gmf/gmf.hpp"
#include "gmf/models/pixel_projection.hpp"

namespace gmf::models {

int64_t texture_input_dim(int64_t in_dim, TextureConcat mode) {
    return mode == TextureConcat::kRgb ? in_dim + 6 : in_dim;
}

void validate_texture_input(const BackboneInput& input, TextureConcat mode, const std::string& who) {
    if (mode == TextureConcat::kNone) return;
    validate_gmf_images(input, who);
    for (const auto* f : {"src_pixels", "tgt_pixels"}) {
        const torch::Tensor& t = std::string(f) == "src_pixels" ? input.src_pixels : input.tgt_pixels;
        if (!t.defined()) {
            throw InvalidArgument(who + ": BackboneInput." + f +
                                  " is undefined; the texture baseline needs each end point's "
                                  "pixel (the views' intrinsics, models/pixel_projection.hpp)");
        }
    }
}

torch::Tensor texture_corr(const BackboneInput& input, TextureConcat mode) {
    if (mode != TextureConcat::kRgb) return input.corr;
    // [B, 3, N] -> [B, N, 3]
    const torch::Tensor src_rgb = sample_at_pixels(input.src_image, input.src_pixels).permute({0, 2, 1});
    const torch::Tensor tgt_rgb = sample_at_pixels(input.tgt_image, input.tgt_pixels).permute({0, 2, 1});
    return torch::cat({input.corr.narrow(2, 0, 3), src_rgb, input.corr.narrow(2, 3, 3), tgt_rgb}, 2);
}

TextureFeaturesImpl::TextureFeaturesImpl(int64_t channels_) : channels(channels_) { reset(); }

void TextureFeaturesImpl::reset() {
    if (channels <= 0) {
        throw InvalidArgument("TextureFeatures: channels = " + std::to_string(channels) +
                              ": must be positive");
    }
    image_encoder = register_module("image_encoder", ImageEncoder(ImageEncoderOptions()));
    const int64_t ci = ResNet34Layer2Impl::kOutChannels;
    proj = register_module("proj", torch::nn::Conv1d(torch::nn::Conv1dOptions(channels + 2 * ci,
                                                                              channels, 1)));
}

torch::Tensor TextureFeaturesImpl::sample(const BackboneInput& input) {
    // Source first, two calls (BatchNorm statistics per view set), as GMF's encoder.
    const torch::Tensor fs = sample_at_pixels(image_encoder->forward(input.src_image), input.src_pixels);
    const torch::Tensor ft = sample_at_pixels(image_encoder->forward(input.tgt_image), input.tgt_pixels);
    return torch::cat({fs, ft}, 1);
}

torch::Tensor TextureFeaturesImpl::fuse(const torch::Tensor& feat, const torch::Tensor& sampled) {
    return proj->forward(torch::cat({feat, sampled}, 1));
}

}  // namespace gmf::models
