// SPDX-License-Identifier: MIT
#include "gmf/training/image_cache.hpp"

#include "gmf/core/error.hpp"
#include "gmf/io/image.hpp"
#include "gmf/io/rgbd.hpp"

namespace gmf::training {

ImageCache::ImageCache(models::ImagePreprocessing options) : options_(options) {
    options_.validate();
}

const torch::Tensor& ImageCache::get(const std::filesystem::path& path) {
    auto it = images_.find(path);
    if (it != images_.end()) return it->second;
    if (path.empty()) throw IoError("ImageCache: an empty image path (the pair has no view)");
    torch::Tensor t = models::image_tensor(io::read_color_image(path), options_);
    return images_.emplace(path, std::move(t)).first->second;
}

torch::Tensor ImageCache::perturbed(const std::filesystem::path& path,
                                    const data::ImagePerturbation& p, Rng& rng) {
    if (p.kind == data::PerturbationKind::none) return get(path);
    auto it = decoded_.find(path);
    if (it == decoded_.end()) {
        if (path.empty()) throw IoError("ImageCache: an empty image path (the pair has no view)");
        it = decoded_.emplace(path, io::read_color_image(path)).first;
    }
    return models::image_tensor(data::perturb_image(it->second, p, rng), options_);
}

const ViewCamera& ImageCache::camera(const std::filesystem::path& image) {
    auto it = cameras_.find(image);
    if (it != cameras_.end()) return it->second;
    if (image.empty()) throw IoError("ImageCache: an empty image path (the pair has no view)");
    const std::filesystem::path intrinsics = image.parent_path() / "camera-intrinsics.txt";
    if (!std::filesystem::exists(intrinsics)) {
        throw IoError(intrinsics.string() + ": no such file; the pixels of " + image.string() +
                      " need its camera's intrinsics");
    }
    // K is for the image's own size: decoded once here for it (not kept).
    const auto d = decoded_.find(image);
    int width = 0, height = 0;
    if (d != decoded_.end()) {
        width = d->second.width;
        height = d->second.height;
    } else {
        const ColorImage im = io::read_color_image(image);
        width = im.width;
        height = im.height;
    }
    ViewCamera c;
    c.K = io::read_intrinsics(intrinsics, width, height);
    return cameras_.emplace(image, c).first->second;
}

void ImageCache::forget(const std::filesystem::path& path) {
    images_.erase(path);
    decoded_.erase(path);
    cameras_.erase(path);
}

torch::Tensor ImageCache::batch(const std::vector<std::filesystem::path>& paths) {
    std::vector<torch::Tensor> images;
    images.reserve(paths.size());
    for (const auto& p : paths) images.push_back(get(p));
    return torch::stack(images, 0);
}

}  // namespace gmf::training
