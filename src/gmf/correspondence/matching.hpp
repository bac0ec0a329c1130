// SPDX-License-Identifier: MIT
// Putative correspondences from descriptors (spec §6: nearest neighbour in FPFH space, not mutual).
#pragma once

#include "gmf/core/correspondences.hpp"
#include "gmf/geometry/fpfh.hpp"

namespace gmf::correspondence {

struct MatchOptions {
    // Keep only pairs that are each other's nearest neighbour. Off by default: spec §6 matches
    // every source keypoint (the learned rejectors expect the low inlier ratio of plain NN).
    bool mutual = false;
};

// Every source keypoint -> its nearest target keypoint in descriptor space (squared L2), in
// source-keypoint order; src_index/tgt_index index the keypoint clouds. With `mutual`, pairs whose
// target's nearest source keypoint is another one are dropped. Throws InvalidArgument when a side
// is empty, descriptor rows differ from the cloud size, or dimensions differ. Ties go to the
// lowest target row (geometry/descriptor_scan.hpp); the result is the same for any thread count.
Correspondences match_descriptors(const geometry::Keypoints& src, const geometry::Keypoints& tgt,
                                  const MatchOptions& options = {});

}  // namespace gmf::correspondence
