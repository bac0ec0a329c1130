// SPDX-License-Identifier: MIT
// Ground-truth inlier labels (spec §5/§6): correspondence i is an inlier iff ||T p_i - q_i|| < tau.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "gmf/core/correspondences.hpp"

namespace gmf::correspondence {

// One 0/1 label per correspondence. tau in metres (3DMatch 0.10, KITTI 0.6), finite and > 0, else
// InvalidArgument; mismatched src/tgt lengths throw too.
std::vector<std::uint8_t> inlier_labels(const Correspondences& c, const Eigen::Matrix4d& T_tgt_src,
                                        double tau);

// Fraction of non-zero labels; 0 for an empty vector (no correspondence is no inlier).
double inlier_ratio(const std::vector<std::uint8_t>& labels);

}  // namespace gmf::correspondence
