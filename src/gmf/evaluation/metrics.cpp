// SPDX-License-Identifier: MIT
#include "gmf/evaluation/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "gmf/core/error.hpp"

namespace gmf::evaluation {

double rotation_error_deg(const Eigen::Matrix3d& R, const Eigen::Matrix3d& R_gt) {
    const double c = std::clamp(((R.transpose() * R_gt).trace() - 1.0) / 2.0, -1.0, 1.0);
    return std::acos(c) * 180.0 / M_PI;
}

double translation_error_m(const Eigen::Vector3d& t, const Eigen::Vector3d& t_gt) {
    return (t - t_gt).norm();
}

InlierScores inlier_scores(const std::vector<std::uint8_t>& predicted,
                           const std::vector<std::uint8_t>& labels) {
    if (predicted.size() != labels.size()) {
        throw InvalidArgument("inlier_scores: " + std::to_string(predicted.size()) +
                              " predictions for " + std::to_string(labels.size()) + " labels");
    }
    std::size_t n_predicted = 0, n_true = 0, n_both = 0;
    for (std::size_t i = 0; i < labels.size(); ++i) {
        const bool p = predicted[i] != 0, l = labels[i] != 0;
        n_predicted += p;
        n_true += l;
        n_both += p && l;
    }
    return inlier_scores_from_counts(n_predicted, n_true, n_both);
}

InlierScores inlier_scores_from_counts(std::size_t predicted, std::size_t true_inliers,
                                       std::size_t true_positives) {
    if (true_positives > predicted || true_positives > true_inliers) {
        throw InvalidArgument("inlier_scores: " + std::to_string(true_positives) +
                              " true positives of " + std::to_string(predicted) +
                              " predicted and " + std::to_string(true_inliers) + " true inliers");
    }
    InlierScores s;
    s.predicted = predicted;
    s.true_inliers = true_inliers;
    s.true_positives = true_positives;
    s.precision = s.predicted ? double(s.true_positives) / double(s.predicted) : 0.0;
    s.recall = s.true_inliers ? double(s.true_positives) / double(s.true_inliers) : 0.0;
    s.f1 = s.precision + s.recall > 0 ? 2 * s.precision * s.recall / (s.precision + s.recall) : 0.0;
    return s;
}

double ranking_auc(const std::vector<double>& scores, const std::vector<std::uint8_t>& labels) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    if (scores.size() != labels.size() || scores.empty()) return nan;
    for (double v : scores) {
        if (!std::isfinite(v)) return nan;
    }
    // Mann-Whitney U from the ranks of the sorted scores, tied runs sharing their mean rank.
    std::vector<std::size_t> order(scores.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::sort(order.begin(), order.end(),
              [&](std::size_t a, std::size_t b) { return scores[a] < scores[b]; });
    double rank_sum = 0.0;
    std::size_t positives = 0;
    for (std::size_t i = 0; i < order.size();) {
        std::size_t j = i;
        while (j < order.size() && scores[order[j]] == scores[order[i]]) ++j;
        const double mean_rank = 0.5 * double(i + 1 + j);  // ranks i+1 .. j
        for (std::size_t k = i; k < j; ++k) {
            if (labels[order[k]]) {
                rank_sum += mean_rank;
                ++positives;
            }
        }
        i = j;
    }
    const std::size_t negatives = scores.size() - positives;
    if (positives == 0 || negatives == 0) return nan;
    const double p = double(positives);
    return (rank_sum - p * (p + 1) / 2) / (p * double(negatives));
}

}  // namespace gmf::evaluation
