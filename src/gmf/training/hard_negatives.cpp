// SPDX-License-Identifier: MIT
#include "gmf/training/hard_negatives.hpp"

#include <cmath>
#include <string>

#include "gmf/core/error.hpp"
#include "gmf/correspondence/labels.hpp"
#include "gmf/evaluation/metrics.hpp"

namespace gmf::training {

void HardNegativeOptions::validate() const {
    search.validate();
    const auto check = [](double v, const char* name) {
        if (!std::isfinite(v) || v < 0) {
            throw InvalidArgument(std::string("HardNegativeOptions.") + name + " = " +
                                  std::to_string(v) + ": must be finite and >= 0");
        }
    };
    check(max_rotation_deg, "max_rotation_deg");
    check(max_translation_m, "max_translation_m");
    check(min_relative_inliers, "min_relative_inliers");
}

HardNegatives hard_negatives(const Correspondences& c, const Eigen::Matrix4d& T_gt_tgt_src,
                             const HardNegativeOptions& options) {
    options.validate();
    const double tau = options.search.inlier_threshold;
    HardNegatives out;
    out.mask.assign(c.size(), 0);
    const std::vector<std::uint8_t> truth = correspondence::inlier_labels(c, T_gt_tgt_src, tau);
    for (std::uint8_t t : truth) out.true_inliers += t;

    const Eigen::Matrix3d R_gt = T_gt_tgt_src.topLeftCorner<3, 3>();
    const Eigen::Vector3d t_gt = T_gt_tgt_src.topRightCorner<3, 1>();
    const estimators::SC2PCRHypothesis* strongest = nullptr;
    const std::vector<estimators::SC2PCRHypothesis> hypotheses =
        estimators::sc2pcr_hypotheses(c, options.search);
    for (const auto& h : hypotheses) {
        const bool wrong =
            evaluation::rotation_error_deg(h.T_tgt_src.topLeftCorner<3, 3>(), R_gt) >
                options.max_rotation_deg ||
            evaluation::translation_error_m(h.T_tgt_src.topRightCorner<3, 1>(), t_gt) >
                options.max_translation_m;
        if (wrong && (!strongest || h.inliers > strongest->inliers)) strongest = &h;
    }
    if (!strongest ||
        double(strongest->inliers) < options.min_relative_inliers * double(out.true_inliers)) {
        return out;
    }
    out.wrong_inliers = strongest->inliers;
    const std::vector<std::uint8_t> fooled =
        correspondence::inlier_labels(c, strongest->T_tgt_src, tau);
    for (std::size_t i = 0; i < c.size(); ++i) {
        out.mask[i] = fooled[i] && !truth[i];
        out.count += out.mask[i];
    }
    return out;
}

double hard_auc(const std::vector<double>& scores, const std::vector<std::uint8_t>& truth,
                const HardNegatives& hard) {
    if (scores.size() != truth.size() || hard.mask.size() != truth.size()) {
        throw InvalidArgument("hard_auc: " + std::to_string(scores.size()) + " scores, " +
                              std::to_string(truth.size()) + " labels and " +
                              std::to_string(hard.mask.size()) + " hard-negative flags");
    }
    std::vector<double> kept;
    std::vector<std::uint8_t> labels;
    for (std::size_t i = 0; i < truth.size(); ++i) {
        if (truth[i] || hard.mask[i]) {
            kept.push_back(scores[i]);
            labels.push_back(truth[i]);
        }
    }
    return evaluation::ranking_auc(kept, labels);
}

}  // namespace gmf::training
