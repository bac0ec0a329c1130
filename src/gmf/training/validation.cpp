// SPDX-License-Identifier: MIT
#include "gmf/training/validation.hpp"

#include <chrono>

#include "gmf/core/error.hpp"
#include "gmf/core/progress.hpp"
#include "gmf/core/rng.hpp"
#include "gmf/correspondence/labels.hpp"
#include "gmf/correspondence/sampling.hpp"
#include "gmf/models/inference.hpp"

namespace gmf::training {

std::vector<evaluation::PairResult> validate_backbone(models::Backbone& backbone,
                                                      const std::vector<PairSample>& pairs,
                                                      const ValidationOptions& options,
                                                      Progress* progress) {
    options.protocol.validate();
    // The safeguard is an inference option of the model: set for this call, restored after it.
    struct InferenceScope {
        models::Backbone& backbone;
        models::InferenceOptions previous;
        ~InferenceScope() { backbone.configure_inference(previous); }
    } scope{backbone, backbone.inference_options()};
    models::InferenceOptions inference = scope.previous;
    inference.dgr_safeguard = options.dgr_safeguard;
    backbone.configure_inference(inference);
    std::vector<evaluation::PairResult> out;
    const Rng base(options.seed ^ 0x76616c6964ULL);  // its own stream: not the training draws
    for (std::size_t k = 0; k < pairs.size(); ++k) {
        const PairSample& p = pairs[k];
        Correspondences c = p.correspondences;
        if (options.num_correspondences && c.size() > options.num_correspondences) {
            Rng rng = base.fork(k);
            c = correspondence::sample_correspondences(c, options.num_correspondences, rng);
        }
        evaluation::PairResult r = evaluation::pair_result_for(p);
        const auto labels =
            correspondence::inlier_labels(c, p.T_gt, options.protocol.inlier_threshold_m);
        r.num_correspondences = c.size();
        r.input_inlier_ratio = correspondence::inlier_ratio(labels);
        torch::Tensor src_image, tgt_image;
        if (options.images) {
            require_views(p, "GMF validation needs both views");
            src_image = options.images->get(p.src_image);
            tgt_image = options.images->get(p.tgt_image);
        }
        const ViewCamera *src_camera = nullptr, *tgt_camera = nullptr;
        if (options.pixels) {
            if (!options.images) {
                throw InvalidArgument("ValidationOptions.pixels needs ValidationOptions.images "
                                      "(the cameras sit beside the views)");
            }
            require_views(p, "a model that reads pixels needs both views' cameras");
            src_camera = &options.images->camera(p.src_image);
            tgt_camera = &options.images->camera(p.tgt_image);
        }
        const auto t0 = std::chrono::steady_clock::now();
        const estimators::RegistrationResult est =
            models::infer_correspondences(backbone, c, src_image, tgt_image, src_camera, tgt_camera);
        r.time_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                        .count();
        r.valid = est.valid;
        r.reason = est.reason;
        r.T_tgt_src = est.T_tgt_src;
        r.inliers = evaluation::inlier_scores(
            est.inlier_mask.size() == labels.size() ? est.inlier_mask
                                                    : std::vector<std::uint8_t>(labels.size(), 0),
            labels);
        r.weight_auc = evaluation::ranking_auc(est.inlier_probability, labels);
        if (options.hard_auc && est.inlier_probability.size() == labels.size()) {
            HardNegativeOptions hard = options.hard;
            hard.search.inlier_threshold = options.protocol.inlier_threshold_m;
            const HardNegatives h = hard_negatives(c, p.T_gt, hard);
            r.hard_auc = hard_auc(est.inlier_probability, labels, h);
            r.outvoted = h.count && h.wrong_inliers >= h.true_inliers;
        }
        evaluation::score_pair(r, options.protocol);
        out.push_back(std::move(r));
        if (progress) progress->tick(1);
    }
    return out;
}

}  // namespace gmf::training
