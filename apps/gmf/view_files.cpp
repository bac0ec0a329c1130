// SPDX-License-Identifier: MIT
#include "view_files.hpp"

#include <iostream>

#include "gmf/core/error.hpp"
#include "gmf/io/image.hpp"
#include "gmf/io/rgbd.hpp"

namespace gmf::app {

PairViews read_view_files(const ViewFiles& files) {
    PairViews views;
    if (!files.src_image.empty()) {
        views.src_image = io::read_color_view(files.src_image);
        views.src_name = files.src_image;
    }
    if (!files.tgt_image.empty()) {
        views.tgt_image = io::read_color_view(files.tgt_image);
        views.tgt_name = files.tgt_image;
    }
    const auto camera = [](const std::string& intrinsics, const std::string& image,
                           const ColorImage& im, const char* side) {
        if (image.empty()) {
            throw InvalidArgument(std::string("--") + side + "-intrinsics " + intrinsics +
                                  ": needs --" + side + "-image (K is that image's camera)");
        }
        return ViewCamera{io::read_intrinsics(intrinsics, im.width, im.height)};
    };
    if (!files.src_intrinsics.empty()) {
        views.src_camera = camera(files.src_intrinsics, files.src_image, views.src_image, "src");
    }
    if (!files.tgt_intrinsics.empty()) {
        views.tgt_camera = camera(files.tgt_intrinsics, files.tgt_image, views.tgt_image, "tgt");
    }
    return views;
}

void check_views_for_method(const ViewFiles& files, const PairViews& views,
                            const pipeline::RegisterOptions& options, bool auto_chosen) {
    const bool fused = options.estimator.needs_images;
    if ((!files.src_image.empty() || !files.tgt_image.empty()) && !fused) {
        std::cerr << "gmf register: warning: --method " << options.method
                  << (auto_chosen ? " (auto)" : "")
                  << (options.estimator ? " (this model was trained without images)" : "")
                  << " does not read images; --src-image/--tgt-image only checked\n";
    }
    if (fused && !views.has_images()) {
        throw InvalidArgument("--method " + options.method +
                              ": this model was trained with GMF and fuses the two views; "
                              "give --src-image and --tgt-image");
    }
}

}  // namespace gmf::app
