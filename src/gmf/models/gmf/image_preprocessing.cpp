// SPDX-License-Identifier: MIT
#include "gmf/models/gmf/image_preprocessing.hpp"

#include <cmath>
#include <sstream>
#include <string>

#include "gmf/core/error.hpp"

namespace gmf::models {

namespace {

void require_preprocessing(bool ok, const std::string& field, const std::string& why) {
    if (!ok) throw InvalidArgument("ImagePreprocessing." + field + ": " + why);
}

}  // namespace

void ImagePreprocessing::validate() const {
    require_preprocessing(width > 0, "width", std::to_string(width) + " must be positive");
    require_preprocessing(height > 0, "height", std::to_string(height) + " must be positive");
    for (int c = 0; c < 3; ++c) {
        require_preprocessing(std::isfinite(mean[c]), "mean", "must be finite");
        require_preprocessing(std::isfinite(std[c]) && std[c] > 0, "std", "must be finite and > 0");
    }
}

torch::Tensor preprocess_images(const torch::Tensor& images, const ImagePreprocessing& options) {
    options.validate();
    if (!images.defined() || images.dim() != 4 || images.size(1) != 3) {
        std::ostringstream shape;
        if (images.defined()) shape << images.sizes();
        throw InvalidArgument("preprocess_images: images have shape " +
                              (images.defined() ? shape.str() : std::string("undefined")) +
                              ", expected [B, 3, H, W]");
    }
    torch::Tensor x = images.to(torch::kFloat32);
    if (x.size(2) != options.height || x.size(3) != options.width) {
        // cv2.resize(INTER_LINEAR) on a float image: source coordinate (d + ½)·in/out − ½,
        // clamped to the edge, two-tap linear weights, no antialiasing — torch's bilinear with
        // align_corners = false and the scale taken from the sizes.
        x = torch::nn::functional::interpolate(
            x, torch::nn::functional::InterpolateFuncOptions()
                   .size(std::vector<int64_t>{options.height, options.width})
                   .mode(torch::kBilinear)
                   .align_corners(false));
    }
    if (options.imagenet_normalize) {
        const auto per_channel = [&](const std::array<float, 3>& v) {
            return torch::tensor({v[0], v[1], v[2]}, x.options()).view({1, 3, 1, 1});
        };
        x = (x - per_channel(options.mean)) / per_channel(options.std);
    }
    return x;
}

torch::Tensor image_tensor(const ColorImage& image, const ImagePreprocessing& options) {
    if (image.empty()) throw InvalidArgument("image_tensor: the image is empty");
    const auto expected = static_cast<std::size_t>(image.width) * image.height * 3;
    if (image.data.size() != expected) {
        throw InvalidArgument("image_tensor: the buffer has " + std::to_string(image.data.size()) +
                              " bytes, expected width·height·3 = " + std::to_string(expected));
    }
    const torch::Tensor u8 = torch::from_blob(const_cast<std::uint8_t*>(image.data.data()),
                                              {image.height, image.width, 3}, torch::kUInt8);
    // u8 / 255 in float32, as the fixture's (and matplotlib's) PNG decoding gives.
    const torch::Tensor chw = u8.permute({2, 0, 1}).to(torch::kFloat32).div(255.0f);
    return preprocess_images(chw.unsqueeze(0), options)[0].contiguous();
}

torch::Tensor image_batch(const std::vector<ColorImage>& images,
                          const ImagePreprocessing& options) {
    if (images.empty()) throw InvalidArgument("image_batch: no images");
    std::vector<torch::Tensor> items;
    items.reserve(images.size());
    for (const ColorImage& image : images) items.push_back(image_tensor(image, options));
    return torch::stack(items);
}

}  // namespace gmf::models
