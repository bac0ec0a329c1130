// SPDX-License-Identifier: MIT
// Validation of a backbone on prepared pairs with the test protocol (spec §6): each pair in its
// own frame (no augmentation), optionally subsampled the same way every epoch, scored by
// src/gmf/evaluation (RR, RE, TE, IP, IR, F1).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "gmf/evaluation/protocol.hpp"
#include "gmf/models/backbone.hpp"
#include "gmf/training/hard_negatives.hpp"
#include "gmf/training/image_cache.hpp"
#include "gmf/training/pair_cache.hpp"

namespace gmf {
class Progress;
}

namespace gmf::training {

struct ValidationOptions {
    std::size_t num_correspondences = 1000;  // per pair; 0 = all of them
    std::uint64_t seed = 0;                   // of the subsets: pair k always gets the same one
    evaluation::Protocol protocol;            // 3DMatch thresholds by default
    // GMF: the pairs' views come from here (each pair must have both); null for geometry-only
    // backbones.
    ImageCache* images = nullptr;
    // Models that read each correspondence's pixel (the texture baselines, --gmf-pixel-pe): each
    // pair's two cameras come from `images` (ImageCache::camera, camera-intrinsics.txt).
    bool pixels = false;
    // DGR's RANSAC safeguard during validation. Off by default: with it on, the val RR that picks
    // best.pt measures the safeguard's RANSAC whenever the classifier's Σw is small, not the
    // network (found 2026-12-18: 72.7% val RR while the weights had collapsed to 0).
    bool dgr_safeguard = false;
    // The hard AUC of each pair (PairResult::hard_auc; docs/training.md "Where RR is lost"): the
    // strongest wrong SC²-PCR hypothesis of its set, whatever its strength, its search at the
    // protocol's τ. About 0.2 s a pair of 1,000; only for models that give probabilities.
    bool hard_auc = true;
    HardNegativeOptions hard{estimators::SC2PCROptions{}, 15.0, 0.30, 0.0};
};

// One PairResult per pair (dataset order). `progress`, when given, gets one tick per pair.
std::vector<evaluation::PairResult> validate_backbone(models::Backbone& backbone,
                                                      const std::vector<PairSample>& pairs,
                                                      const ValidationOptions& options,
                                                      Progress* progress = nullptr);

}  // namespace gmf::training
