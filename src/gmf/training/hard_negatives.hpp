// SPDX-License-Identifier: MIT
// Hard negatives for the classification loss (issue 16 item 6, beyond the paper). Where the
// campaign's models lose RR is the choice among hypotheses: a consistent set of false matches
// (a room's symmetry, repeated objects) gets more inliers than the true set (docs/training.md
// "Where RR is lost"). The plain BCE hardly sees those false matches, a few dozen among ~1,000.
// This finds them the way the solvers meet them: the strongest wrong SC²-PCR hypothesis of a
// training set, and the ground-truth outliers that are its inliers. Torch-free.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "gmf/core/correspondences.hpp"
#include "gmf/estimators/sc2pcr.hpp"

namespace gmf::training {

struct HardNegativeOptions {
    // The hypothesis search; its inlier_threshold is also τ of the ground-truth labels.
    estimators::SC2PCROptions search;
    // A hypothesis is wrong when it misses the ground truth by more than these (3DMatch's
    // success thresholds, spec §6).
    double max_rotation_deg = 15.0;
    double max_translation_m = 0.30;
    // A wrong hypothesis competes when it has at least this share of the ground truth's inlier
    // count; weaker ones would not have been chosen, so their inliers are not marked.
    double min_relative_inliers = 0.5;
    void validate() const;  // throws InvalidArgument naming the field
};

struct HardNegatives {
    std::vector<std::uint8_t> mask;  // one per correspondence: 1 = a hard negative
    std::size_t count = 0;           // ones in mask
    std::size_t true_inliers = 0;    // ground-truth inliers of the set at τ
    std::size_t wrong_inliers = 0;   // the strongest wrong hypothesis' inliers (0: none found)
};

// The ground-truth outliers of `c` that are inliers (at τ) of its strongest wrong SC²-PCR
// hypothesis, when that hypothesis competes; all zeros otherwise. Deterministic; the answer does
// not depend on the thread count.
HardNegatives hard_negatives(const Correspondences& c, const Eigen::Matrix4d& T_gt_tgt_src,
                             const HardNegativeOptions& options = {});

// The "hard AUC" (docs/training.md "Where RR is lost"): how well `scores` rank the ground-truth
// inliers (`truth`) above the hard negatives alone, the false matches the solver must outvote;
// every other outlier is left out. 0.5 is chance; below it, the model prefers the wrong set. NaN
// when either side is empty. Sizes must agree (InvalidArgument otherwise).
double hard_auc(const std::vector<double>& scores, const std::vector<std::uint8_t>& truth,
                const HardNegatives& hard);

}  // namespace gmf::training
