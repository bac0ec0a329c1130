// SPDX-License-Identifier: MIT
// The reference views of a dataset as image-encoder inputs, read and preprocessed once per file
// and kept: training visits every fragment's image each epoch, and decoding plus resizing a PNG
// costs more than the encoder's share of a small batch. 160×120 float RGB is 230 kB an image,
// so a 640-fragment synthetic train split holds ~150 MB.
#pragma once

#include <torch/torch.h>

#include <filesystem>
#include <map>
#include <vector>

#include "gmf/core/image.hpp"
#include "gmf/core/pair_views.hpp"
#include "gmf/core/rng.hpp"
#include "gmf/data/image_perturbation.hpp"
#include "gmf/models/gmf/image_preprocessing.hpp"

namespace gmf::training {

class ImageCache {
   public:
    explicit ImageCache(models::ImagePreprocessing options = {});

    // [3, H, W] float32 on the CPU. Throws IoError/FormatError naming the file when it is
    // missing or not a colour image.
    const torch::Tensor& get(const std::filesystem::path& path);
    // [B, 3, H, W] of several files, in order.
    torch::Tensor batch(const std::vector<std::filesystem::path>& paths);
    // Image augmentation: the file perturbed in 8-bit colour at its own size (as a camera would
    // have seen it), then preprocessed. Decoded files are kept too (~230 kB at 320×240).
    torch::Tensor perturbed(const std::filesystem::path& path, const data::ImagePerturbation& p,
                            Rng& rng);

    // The camera of a view (core/pair_views.hpp): camera-intrinsics.txt beside the image (the
    // 3DMatch / `gmf synth` fragment layout), for the image's own size, T_cam_cloud = identity
    // (fragments are expressed in their image's camera). Read once per file. IoError naming the
    // intrinsics file when it is missing.
    const ViewCamera& camera(const std::filesystem::path& image);

    // Drops what is kept of one file (a streamed scene that left the pool).
    void forget(const std::filesystem::path& path);

    const models::ImagePreprocessing& options() const { return options_; }
    std::size_t size() const { return images_.size(); }

   private:
    models::ImagePreprocessing options_;
    std::map<std::filesystem::path, torch::Tensor> images_;
    std::map<std::filesystem::path, ColorImage> decoded_;
    std::map<std::filesystem::path, ViewCamera> cameras_;
};

}  // namespace gmf::training
