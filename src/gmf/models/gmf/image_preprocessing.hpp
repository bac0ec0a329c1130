// SPDX-License-Identifier: MIT
// Turning a colour image into the image encoder's input, as the reference data loaders do
// (GMF_PointDSC/datasets/ThreeDMatch.py + utils/uio.py at 72e51f7): RGB, pixels in [0, 1]
// (matplotlib's imread of a PNG), resized to W×H with cv2.resize(INTER_LINEAR) when the size
// differs — bilinear with half-pixel centres, edge-clamped, no antialiasing — then HWC → CHW.
// The reference does not normalise; ImageNet mean/std is an option for ImageNet-pretrained
// encoders.
#pragma once

#include <torch/torch.h>

#include <array>
#include <vector>

#include "gmf/core/image.hpp"

namespace gmf::models {

struct ImagePreprocessing {
    int64_t width = 160;   // W (the reference's image_W)
    int64_t height = 120;  // H (image_H): 160×120 → 20×15 = 300 tokens after stride 8
    // (x − mean) / std per channel after the [0, 1] scaling; off in the reference.
    bool imagenet_normalize = false;
    std::array<float, 3> mean = {0.485f, 0.456f, 0.406f};  // torchvision's ImageNet statistics
    std::array<float, 3> std = {0.229f, 0.224f, 0.225f};
    void validate() const;  // throws InvalidArgument naming the field
};

// One 8-bit RGB image -> [3, H, W] float32 on the CPU. InvalidArgument for an empty image or a
// buffer whose size is not width·height·3.
torch::Tensor image_tensor(const ColorImage& image, const ImagePreprocessing& options = {});

// Images already as tensors, [B, 3, h, w] float in [0, 1] on any device -> [B, 3, H, W] float32
// on the same device: resized (if h×w ≠ H×W) and normalised as `options` says.
torch::Tensor preprocess_images(const torch::Tensor& images,
                                const ImagePreprocessing& options = {});

// A batch from several images (each resized on its own, so sizes may differ): [B, 3, H, W].
torch::Tensor image_batch(const std::vector<ColorImage>& images,
                          const ImagePreprocessing& options = {});

}  // namespace gmf::models
