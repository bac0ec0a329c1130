// SPDX-License-Identifier: MIT
#include "gmf/training/image_token_cache.hpp"

#include "gmf/core/error.hpp"

namespace gmf::training {

ImageTokenCache::ImageTokenCache(models::ImageEncoderImpl& encoder, ImageCache& images)
    : encoder_(encoder), images_(images) {
    if (!encoder.options.frozen()) {
        throw InvalidArgument("ImageTokenCache: the image encoder is trainable; its tokens change "
                              "every step and cannot be cached (freeze it first)");
    }
}

torch::Tensor ImageTokenCache::of_images(const torch::Tensor& images) {
    torch::NoGradGuard no_grad;
    return encoder_.tokens(images).contiguous();
}

const torch::Tensor& ImageTokenCache::get(const std::filesystem::path& path) {
    auto it = tokens_.find(path);
    if (it != tokens_.end()) return it->second;
    // Encoded alone (batch of one), so a view's tokens do not depend on which batch met it first.
    torch::Tensor t = of_images(images_.get(path).unsqueeze(0)).squeeze(0).clone();
    return tokens_.emplace(path, std::move(t)).first->second;
}

torch::Tensor ImageTokenCache::batch(const std::vector<std::filesystem::path>& paths) {
    std::vector<torch::Tensor> tokens;
    tokens.reserve(paths.size());
    for (const auto& p : paths) tokens.push_back(get(p));
    return torch::stack(tokens, 0);
}

}  // namespace gmf::training
