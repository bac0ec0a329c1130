// SPDX-License-Identifier: MIT
#include "gmf/pipeline/learned_estimator.hpp"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <mutex>
#include <thread>

#include "gmf/core/error.hpp"
#include "gmf/core/pair_views.hpp"
#include "gmf/estimators/safeguard.hpp"
#include "gmf/models/backbone.hpp"
#include "gmf/models/gmf/image_preprocessing.hpp"
#include "gmf/training/checkpoint.hpp"
#include "gmf/models/inference.hpp"

namespace gmf::pipeline {

namespace {

// infer_correspondences' sigmoid(logit) per correspondence, with a non-finite one (a diverged
// model) as 0: the selection then samples around it, and the solver's non-finite T is no
// candidate anyway. Empty when the solver did not run (< 3 correspondences).
std::vector<double> finite_probabilities(std::vector<double> p) {
    for (double& v : p) {
        if (!std::isfinite(v)) v = 0.0;
    }
    return p;
}

}  // namespace

LearnedEstimatorOptions learned_estimator_options(const std::string& model,
                                                  const std::filesystem::path& weights,
                                                  const estimators::RANSACOptions& ransac,
                                                  std::uint64_t seed, std::optional<bool> gmf) {
    LearnedEstimatorOptions o;
    o.model = model;
    o.weights = weights;
    o.safeguard_ransac = ransac;
    o.safeguard_ransac.seed = seed;
    o.backbone.gmf = gmf.value_or(false);
    o.check_gmf = gmf.has_value();
    o.backbone.inlier_threshold = ransac.inlier_threshold;
    return o;
}

void LearnedEstimatorOptions::validate() const {
    if (weights.empty()) {
        throw InvalidArgument("learned method '" + model + "' needs --weights CKPT (a `gmf "
                              "train` checkpoint or a plain state dict)");
    }
    if (threads < 0) {
        throw InvalidArgument("LearnedEstimatorOptions.threads = " + std::to_string(threads) +
                              ": must be >= 0");
    }
    backbone.validate();
    try {
        safeguard_ransac.validate();
    } catch (const InvalidArgument& e) {
        throw InvalidArgument(std::string("LearnedEstimatorOptions.safeguard_ransac: ") +
                              e.what());
    }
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
    // Before any weights move: LibTorch's own error here is a multi-line stack trace.
    if (device.is_cuda() && !torch::cuda::is_available()) {
        throw InvalidArgument("device '" + options.device +
                              "': no CUDA here: this gmf's LibTorch has no CUDA support (Debian's "
                              "libtorch-dev is CPU-only) or no GPU is visible; use cpu");
    }
    if (device.is_cuda() && device.has_index() &&
        device.index() >= static_cast<int>(torch::cuda::device_count())) {
        throw InvalidArgument("device '" + options.device + "': only " +
                              std::to_string(torch::cuda::device_count()) +
                              " CUDA device(s) are visible");
    }
    // LibTorch starts with 1 intra-op thread on these machines (docs/toolchain.md §1); each call
    // runs on `threads` and restores the caller's setting.
    const int threads = options.threads > 0
                            ? options.threads
                            : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    models::BackboneConfig config;
    std::shared_ptr<models::Backbone> backbone =
        training::load_backbone(options.model, options.weights, options.backbone, &config);
    if (options.check_gmf && options.backbone.gmf != config.gmf) {
        throw InvalidArgument(options.weights.string() + ": a " + options.model +
                              (config.gmf ? " trained with GMF" : " trained without GMF") +
                              ", but --gmf " + (options.backbone.gmf ? "on" : "off") +
                              " was asked for (omit --gmf to use it as trained)");
    }
    backbone->configure_inference(options.backbone.inference);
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
    // The selection's τ is the model's, so that it counts inliers as the solver labels them.
    estimators::SafeguardOptions selection;
    selection.ransac = options.safeguard_ransac;
    selection.ransac.inlier_threshold = config.inlier_threshold;
    const auto finish = [model = options.model, safeguard = options.safeguard_on(), selection](
                            const Correspondences& c, estimators::RegistrationResult r) {
        if (r.inlier_probability.empty()) return r;  // too few correspondences: no solver run
        const std::vector<double> p = finite_probabilities(std::move(r.inlier_probability));
        if (safeguard) {
            estimators::RegistrationResult chosen =
                estimators::safeguard(c, r, p, selection).registration;
            chosen.inlier_probability = p;
            return chosen;
        }
        r.inlier_probability = p;
        if (r.valid) {
            const std::string d = estimators::learned_selection_degeneracy(c, r.inlier_mask, p);
            if (!d.empty()) {
                r.valid = false;
                r.reason = model + ": " + d;
            }
        }
        return r;
    };
    estimator.function = [backbone, finish, mutex, threads, preprocessing,
                          gmf = config.needs_images(), pixels = config.needs_pixels(),
                          model = options.model](const Correspondences& c,
                                                 const PairViews& views) {
        std::lock_guard<std::mutex> lock(*mutex);
        const models::ScopedTorchThreads scoped(threads);
        if (!gmf) return finish(c, models::infer_correspondences(*backbone, c));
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
        return finish(c, models::infer_correspondences(
                             *backbone, c, tensor(views.src_image, views.src_name),
                             tensor(views.tgt_image, views.tgt_name),
                             pixels ? &*views.src_camera : nullptr,
                             pixels ? &*views.tgt_camera : nullptr));
    };
    return estimator;
}

std::vector<std::string> learned_method_names() { return models::backbone_names(); }

}  // namespace gmf::pipeline
