// SPDX-License-Identifier: MIT
// The "svd" method: one Procrustes fit over every correspondence. A baseline that shows what
// outlier rejection buys: with 3DMatch FPFH inlier ratios (~5%) it fails.
#pragma once

#include "gmf/core/correspondences.hpp"
#include "gmf/estimators/registration_result.hpp"

namespace gmf::estimators {

// weighted_procrustes(c.src, c.tgt) with unit weights; inlier_mask at inlier_threshold (m).
// Non-finite coordinates or a threshold that is not finite > 0 throw InvalidArgument; < 3
// correspondences or degenerate point sets return valid = false with the reason, the identity and
// an all-zero inlier mask.
RegistrationResult svd_all(const Correspondences& c, double inlier_threshold = 0.10);

}  // namespace gmf::estimators
