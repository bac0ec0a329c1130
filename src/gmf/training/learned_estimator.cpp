// SPDX-License-Identifier: MIT
#include "gmf/training/learned_estimator.hpp"

#include <torch/torch.h>

#include <algorithm>
#include <memory>
#include <mutex>
#include <thread>

#include "gmf/core/error.hpp"
#include "gmf/core/pair_views.hpp"
#include "gmf/models/backbone.hpp"
#include "gmf/models/backbones/dgr.hpp"
#include "gmf/models/backbones/regnet3d.hpp"
#include "gmf/models/gmf/image_preprocessing.hpp"
#include "gmf/training/checkpoint.hpp"
#include "gmf/training/inference.hpp"

namespace gmf::training {

void LearnedEstimatorOptions::validate() const {
    if (weights.empty()) {
        throw InvalidArgument("learned method '" + model + "' needs --weights CKPT (a `gmf "
                              "train` checkpoint or a plain state dict)");
    }
    if (threads < 0) {
        throw InvalidArgument("LearnedEstimatorOptions.threads = " + std::to_string(threads) +
                              ": must be >= 0");
    }
    if (!models::regnet3d_solver_from_name(regnet3d_solver)) {
        throw InvalidArgument("LearnedEstimatorOptions.regnet3d_solver = '" + regnet3d_solver +
                              "': must be regression or svd");
    }
    models::BackboneConfig c;
    c.num_layers = num_layers;
    c.num_channels = num_channels;
    c.sigma_d = sigma_d;
    c.inlier_threshold = inlier_threshold;
    c.validate();
    models::ImagePreprocessing ip;
    ip.width = image_width;
    ip.height = image_height;
    ip.validate();
}

CorrespondenceEstimator make_learned_estimator(const LearnedEstimatorOptions& options) {
    options.validate();
    torch::Device device(torch::kCPU);
    try {
        device = torch::Device(options.device);
    } catch (const c10::Error&) {
        throw InvalidArgument("LearnedEstimatorOptions.device = '" + options.device +
                              "': not a device (cpu, cuda:0, ...)");
    }
    // LibTorch starts with 1 intra-op thread on these machines (docs/toolchain.md §1); each call
    // runs on `threads` and restores the caller's setting.
    const int threads = options.threads > 0
                            ? options.threads
                            : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    models::BackboneConfig fallback;
    fallback.num_layers = options.num_layers;
    fallback.num_channels = options.num_channels;
    fallback.sigma_d = options.sigma_d;
    fallback.inlier_threshold = options.inlier_threshold;
    fallback.gmf = options.gmf.value_or(false);
    models::BackboneConfig config;
    std::shared_ptr<models::Backbone> backbone =
        load_backbone(options.model, options.weights, fallback, &config);
    if (options.gmf && *options.gmf != config.gmf) {
        throw InvalidArgument(options.weights.string() + ": a " + options.model +
                              (config.gmf ? " trained with GMF" : " trained without GMF") +
                              ", but --gmf " + (*options.gmf ? "on" : "off") +
                              " was asked for (omit --gmf to use it as trained)");
    }
    if (auto* dgr = dynamic_cast<models::DGRImpl*>(backbone.get())) {
        dgr->options.safeguard(options.dgr_safeguard);
    }
    if (auto* regnet = dynamic_cast<models::RegNet3DImpl*>(backbone.get())) {
        regnet->options.solver(*models::regnet3d_solver_from_name(options.regnet3d_solver));
    }
    backbone->module().to(device);
    models::ImagePreprocessing preprocessing;
    preprocessing.width = options.image_width;
    preprocessing.height = options.image_height;
    preprocessing.imagenet_normalize = options.imagenet_normalize;
    auto mutex = std::make_shared<std::mutex>();
    CorrespondenceEstimator estimator;
    // GMF and the texture baselines read the views; the baselines and the pixel encoding also
    // their cameras (PairViews::src_camera / tgt_camera).
    estimator.needs_images = config.needs_images();
    estimator.function = [backbone, mutex, threads, preprocessing, gmf = config.needs_images(),
                          pixels = config.needs_pixels(),
                          model = options.model](const Correspondences& c,
                                                 const PairViews& views) {
        std::lock_guard<std::mutex> lock(*mutex);
        const ScopedTorchThreads scoped(threads);
        if (!gmf) return infer_correspondences(*backbone, c);
        if (!views.has_images()) {
            throw InvalidArgument("the " + model + " model reads images, and the " +
                                  (views.src_image.empty() ? "source" : "target") +
                                  " view is missing");
        }
        const auto tensor = [&](const ColorImage& image, const std::string& name) {
            try {
                return models::image_tensor(image, preprocessing);
            } catch (const InvalidArgument& e) {
                throw InvalidArgument((name.empty() ? std::string("image") : name) + ": " +
                                      e.what());
            }
        };
        if (pixels && !views.has_cameras()) {
            throw InvalidArgument("the " + model + " model reads each correspondence's pixel, "
                                  "and the " + (views.src_camera ? "target" : "source") +
                                  " view has no camera (camera-intrinsics.txt)");
        }
        return infer_correspondences(*backbone, c, tensor(views.src_image, views.src_name),
                                     tensor(views.tgt_image, views.tgt_name),
                                     pixels ? &*views.src_camera : nullptr,
                                     pixels ? &*views.tgt_camera : nullptr);
    };
    return estimator;
}

std::vector<std::string> learned_method_names() { return models::backbone_names(); }

}  // namespace gmf::training
