// SPDX-License-Identifier: MIT
// SC²-PCR (Chen et al., "SC²-PCR: A Second Order Spatial Compatibility for Efficient and Robust
// Point Cloud Registration", CVPR 2022): a deterministic estimator over putative correspondences
// that beats RANSAC on FPFH matches without any training.
//
// Two correspondences are compatible when a rigid motion can keep both: their source and target
// lengths differ by less than d (the first-order measure). The second-order measure of i and j is
// the number of correspondences compatible with both, which an outlier rarely shares with an
// inlier. The algorithm: seeds = non-maximum-suppressed leading-eigenvector scores of the soft
// first-order matrix; per seed, the k1 correspondences of highest second-order measure, then the
// k2 of those most compatible with its best, a spectral weighting of them and a weighted Kabsch
// fit; the hypothesis with most inliers wins and is refit on its inliers.
//
// Where this differs from the authors' code (github.com/ZhiChen902/SC2-PCR), and why:
// - more than max_correspondences inputs are thinned by an even stride, not cut to the first ones
//   (ours come in keypoint order, so the first ones would be one end of the scan);
// - when fewer local maxima than seed_ratio × N exist, the rest of the seeds are the strongest
//   non-maxima, in score order (the reference fills them in its sort's unspecified order);
// - a seed with fewer than k1 compatible correspondences uses those it has (the reference pads with
//   incompatible ones, which its second stage then ranks last);
// - ties in every ranking go to the lower index, so a set of inputs gives one answer.
// Its memory is the compatible pairs (8 bytes each, at most N² for a set of all inliers) plus N²
// bits.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "gmf/core/correspondences.hpp"
#include "gmf/estimators/registration_result.hpp"

namespace gmf::estimators {

// Defaults are the authors' 3DMatch configuration (config_json/config_3DMatch.json there); KITTI
// uses d = τ = 0.6 m and a refinement threshold of 1.2 m (RegisterOptions::for_dataset).
struct SC2PCROptions {
    double inlier_threshold = 0.10;       // m: scoring, and the returned inlier mask
    double compatibility_threshold = 0;   // m: d above; 0 = inlier_threshold (as both configs)
    double refine_threshold = 0;          // m: the final refits' inlier distance; 0 = inlier_threshold
    std::size_t max_correspondences = 8000;  // more are thinned evenly to this many
    double seed_ratio = 0.2;              // at most this share of the correspondences seed
    double nms_radius = 0.10;             // m: a seed is the best score within this source radius
    int k1 = 30;                          // first-stage consensus set
    int k2 = 20;                          // second-stage consensus set
    int power_iterations = 10;            // leading eigenvectors (stops early when converged)
    int refine_iterations = 20;           // refits on the inliers (stops when they stop changing)

    // Throws InvalidArgument naming the field and value.
    void validate() const;
};

// One seed's hypothesis, before the final choice: its weighted Kabsch fit (not refined) and its
// inlier count at inlier_threshold over the correspondences SC²-PCR works on (at most
// max_correspondences of them); `seed` is the seed's row in the input.
struct SC2PCRHypothesis {
    Eigen::Matrix4d T_tgt_src = Eigen::Matrix4d::Identity();
    std::size_t inliers = 0;
    std::size_t seed = 0;
};

// Invalid options or non-finite coordinates throw InvalidArgument. Fewer than 3 correspondences,
// a source or target set that is collinear or coincident as a whole, no seed giving a transform,
// or a best hypothesis with fewer than 3 inliers return valid = false with the reason.
// iterations is the number of hypotheses scored; inlier_mask/num_inliers are those of the
// returned T at inlier_threshold over every input correspondence. Runs on the OpenMP threads;
// the answer does not depend on their number.
//
// With extra_seed_scores (one finite score per correspondence, any scale: a learned classifier's
// inlier probabilities), the seeds of those scores join the eigenvector's (same NMS and count;
// the ones already in are not repeated), all on the one compatibility graph, and the hypothesis
// with most inliers among all wins (the eigenvector's on ties). A wrong score thus costs time,
// never the eigenvector's answer. A count other than c.size() or a non-finite score throws.
//
// `hypotheses`, when given, receives what sc2pcr_hypotheses below returns for the same call, so
// that a later choice among them (pipeline/free_space_verification.hpp) needs no second search.
RegistrationResult sc2pcr(const Correspondences& c, const SC2PCROptions& options = {},
                          const std::vector<double>* extra_seed_scores = nullptr,
                          std::vector<SC2PCRHypothesis>* hypotheses = nullptr);

// Every hypothesis sc2pcr chooses from (the seeds whose consensus set fixes a transform), in seed
// order: for callers that judge them otherwise, e.g. training's hard negatives
// (training/hard_negatives.hpp). The same checks and throws as sc2pcr; fewer than 3
// correspondences or a degenerate set give none.
std::vector<SC2PCRHypothesis> sc2pcr_hypotheses(const Correspondences& c,
                                                const SC2PCROptions& options = {},
                                                const std::vector<double>* extra_seed_scores =
                                                    nullptr);

}  // namespace gmf::estimators
