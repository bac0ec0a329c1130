// SPDX-License-Identifier: MIT
// Per-pair metrics of spec §6. Units inside are SI (radians are converted to degrees only here, where
// the protocol states its thresholds in degrees; translations stay in metres until a report).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace gmf::evaluation {

// RE = arccos((tr(R^T R_gt) - 1) / 2), in degrees; the cosine is clamped so that round-off on
// identical rotations gives 0, not NaN.
double rotation_error_deg(const Eigen::Matrix3d& R, const Eigen::Matrix3d& R_gt);

// TE = ||t - t_gt||, in metres.
double translation_error_m(const Eigen::Vector3d& t, const Eigen::Vector3d& t_gt);

// Precision, recall and F1 of a predicted inlier mask against ground-truth labels, in [0, 1].
// Conventions (PointDSC's evaluation): precision is 0 when nothing is predicted, recall is 0 when
// there is no true inlier, F1 is 0 when precision + recall is 0.
struct InlierScores {
    double precision = 0.0;
    double recall = 0.0;
    double f1 = 0.0;
    std::size_t predicted = 0;  // predicted inliers
    std::size_t true_inliers = 0;
    std::size_t true_positives = 0;
};
InlierScores inlier_scores(const std::vector<std::uint8_t>& predicted,
                           const std::vector<std::uint8_t>& labels);

// The same scores from the three counts (what an evaluation's per-pair record keeps, so that a
// merge of sharded runs recomputes them bit for bit).
// How well `scores` rank the ground-truth inliers above the outliers: the ROC AUC (the chance that
// a random inlier scores above a random outlier, ties counting half; 0.5 = no better than chance,
// 1 = every inlier above every outlier). NaN when the sizes differ, a class is empty or a score is
// not finite. A method's inlier probabilities are only worth their name well above 0.5.
double ranking_auc(const std::vector<double>& scores, const std::vector<std::uint8_t>& labels);

InlierScores inlier_scores_from_counts(std::size_t predicted, std::size_t true_inliers,
                                       std::size_t true_positives);

}  // namespace gmf::evaluation
