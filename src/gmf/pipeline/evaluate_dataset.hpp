// SPDX-License-Identifier: MIT
// Runs a method over every pair of a fragment benchmark under the protocol of spec §6.
#pragma once

#include <memory>
#include <vector>

#include "gmf/data/datasets/fragment_dataset.hpp"
#include "gmf/data/image_perturbation.hpp"
#include "gmf/evaluation/protocol.hpp"
#include "gmf/geometry/point_render.hpp"
#include "gmf/pipeline/keypoint_cache.hpp"
#include "gmf/pipeline/register_pair.hpp"

namespace gmf::pipeline {

struct EvaluateOptions {
    RegisterOptions registration;
    evaluation::Protocol protocol;  // 3DMatch by default
    bool progress = true;           // a bar on a terminal, log lines otherwise (stderr)
    // The robustness study (paper Tables 5–6): one view of each pair perturbed, seeded per pair,
    // before an estimator that needs images sees it. 0 = the source view, 1 = the target view.
    data::ImagePerturbation view_perturbation;
    int perturbed_view = 1;
    // Texture-missing mode (issue 4 item 6c, the paper's discussion): a fragment without a
    // reference view gets one rendered from its own cloud into a virtual camera
    // (geometry/point_render.hpp: the identity for a fragment in its reference camera's frame)
    // instead of being an error. Only estimators that need images see it.
    bool render_missing_views = false;
    geometry::PointRenderOptions render;
    // A pair whose files cannot be read or processed (any gmf::Error from its descriptors,
    // matching, views or estimator) stops the evaluation with that error (false, the default), or
    // is recorded as that pair's failure (PairResult::error, the message in reason, one line on
    // stderr) while the others go on (true: `gmf evaluate --keep-going`, scripts/soak).
    bool keep_going = false;
    // Descriptors shared across calls (e.g. every method of an experiment on one benchmark);
    // null = a cache of this call only.
    std::shared_ptr<KeypointCache> keypoints;
    // The first this-many pairs keep what a report draws (EvaluateResult::details): their
    // correspondences, ground-truth labels and the estimator's whole result, inlier
    // probabilities included. 0 = none (the default: an evaluation's memory stays flat).
    std::size_t detailed_pairs = 0;
};

// One evaluated pair as a report draws it: exactly the correspondences the estimator saw and
// exactly what it returned.
struct PairDetail {
    data::FragmentPair pair;
    Correspondences correspondences;
    std::vector<std::uint8_t> labels;  // ground truth, at protocol.inlier_threshold_m
    estimators::RegistrationResult estimate;
};

struct EvaluateResult {
    std::vector<evaluation::PairResult> pairs;  // dataset order
    evaluation::Summary summary;
    double seconds = 0.0;
    std::size_t rendered_views = 0;  // fragments whose view was rendered (texture-missing mode)
    std::size_t errors = 0;          // pairs with PairResult::error
    // With registration.free_space on: the pairs whose estimate it replaced.
    std::size_t free_space_changes = 0;
    // The process's resident memory after each pair, in MiB (scripts/soak watches it for growth).
    std::vector<double> rss_mib;
    std::vector<PairDetail> details;  // the first EvaluateOptions::detailed_pairs pairs
};

// Descriptors are computed once per fragment and shared by its pairs (and by later calls given
// the same options.keypoints; without one, only the current scene's are kept, so memory does not
// grow with the dataset). The seed of a pair is derived
// from (options seed, scene, i, j), so a pair's result does not depend on which other pairs run.
// Ground-truth labels use protocol.inlier_threshold_m.
EvaluateResult evaluate_dataset(const data::FragmentDataset& dataset,
                                const EvaluateOptions& options);

}  // namespace gmf::pipeline
