// SPDX-License-Identifier: MIT
#include "gmf/estimators/svd.hpp"

#include <algorithm>

#include "gmf/correspondence/labels.hpp"
#include "gmf/geometry/procrustes.hpp"

namespace gmf::estimators {

RegistrationResult svd_all(const Correspondences& c, double inlier_threshold) {
    validate_correspondences(c, "svd_all");
    RegistrationResult result;
    const geometry::ProcrustesResult fit = geometry::weighted_procrustes(c.src, c.tgt);
    result.iterations = 1;
    result.T_tgt_src = fit.T_tgt_src;
    // Labels first: they also check the threshold, before a degenerate fit can return.
    result.inlier_mask = correspondence::inlier_labels(c, result.T_tgt_src, inlier_threshold);
    result.num_inliers =
        std::size_t(std::count(result.inlier_mask.begin(), result.inlier_mask.end(), 1));
    if (!fit.valid) {
        // No transform, so no inliers: labels at the identity would be noise.
        result.reason = "svd_all: " + fit.reason;
        std::fill(result.inlier_mask.begin(), result.inlier_mask.end(), std::uint8_t(0));
        result.num_inliers = 0;
        return result;
    }
    result.valid = true;
    return result;
}

}  // namespace gmf::estimators
