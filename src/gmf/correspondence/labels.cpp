// SPDX-License-Identifier: MIT
#include "gmf/correspondence/labels.hpp"

#include <cmath>
#include <string>

#include "gmf/core/error.hpp"

namespace gmf::correspondence {

std::vector<std::uint8_t> inlier_labels(const Correspondences& c, const Eigen::Matrix4d& T_tgt_src,
                                        double tau) {
    if (!(tau > 0.0) || !std::isfinite(tau)) {
        throw InvalidArgument("inlier_labels: tau = " + std::to_string(tau) +
                              ": must be finite and > 0");
    }
    if (c.src.size() != c.tgt.size()) {
        throw InvalidArgument("inlier_labels: " + std::to_string(c.src.size()) +
                              " source points but " + std::to_string(c.tgt.size()) +
                              " target points");
    }
    const Eigen::Matrix3d R = T_tgt_src.topLeftCorner<3, 3>();
    const Eigen::Vector3d t = T_tgt_src.topRightCorner<3, 1>();
    const double tau2 = tau * tau;
    std::vector<std::uint8_t> labels(c.size());
    for (std::size_t i = 0; i < c.size(); ++i) {
        labels[i] = (R * c.src[i] + t - c.tgt[i]).squaredNorm() < tau2;
    }
    return labels;
}

double inlier_ratio(const std::vector<std::uint8_t>& labels) {
    if (labels.empty()) return 0.0;
    std::size_t k = 0;
    for (std::uint8_t l : labels) k += l != 0;
    return double(k) / double(labels.size());
}

}  // namespace gmf::correspondence
