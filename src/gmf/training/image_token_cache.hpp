// SPDX-License-Identifier: MIT
// A frozen image encoder's tokens of every view, computed once per file and kept (issue 16
// item 1). With the encoder frozen its output for a file never changes during a run (its
// BatchNorms stay in eval mode, ImageEncoderOptions::frozen), so the ResNet's forward, which was
// a large share of a GMF training step, runs once per view instead of twice per pair per step.
// The tokens go to BackboneInput::{src,tgt}_image_tokens, which the backbones use instead of the
// images. 300 × 128 float32 (a 160 × 120 view) is 150 kB a view: 10,000 views hold 1.5 GB.
#pragma once

#include <torch/torch.h>

#include <filesystem>
#include <map>
#include <vector>

#include "gmf/models/gmf/image_encoder.hpp"
#include "gmf/training/image_cache.hpp"

namespace gmf::training {

class ImageTokenCache {
   public:
    // `encoder` must be frozen (InvalidArgument otherwise: its output would change as it trains)
    // and outlive the cache; `images` decodes the files.
    ImageTokenCache(models::ImageEncoderImpl& encoder, ImageCache& images);

    // [M, C] tokens of one file, computed without autograd on first use. IoError/FormatError
    // naming the file as ImageCache::get.
    const torch::Tensor& get(const std::filesystem::path& path);
    // [B, M, C] of several files, in order (all views must have one size).
    torch::Tensor batch(const std::vector<std::filesystem::path>& paths);
    // Tokens of images that are not files (perturbed views): [B, 3, H, W] -> [B, M, C], not kept.
    torch::Tensor of_images(const torch::Tensor& images);

    // Drops one file's tokens (a streamed scene that left the pool).
    void forget(const std::filesystem::path& path) { tokens_.erase(path); }

    std::size_t size() const { return tokens_.size(); }

   private:
    models::ImageEncoderImpl& encoder_;
    ImageCache& images_;
    std::map<std::filesystem::path, torch::Tensor> tokens_;
};

}  // namespace gmf::training
