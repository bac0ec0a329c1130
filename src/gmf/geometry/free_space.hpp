// SPDX-License-Identifier: MIT
// Free-space consistency (beyond the paper; docs/sc2pcr.md "Free-space verification"). A
// depth camera sees through the space in front of the surfaces it records. A rigid hypothesis that
// puts the other scan's points into that seen-through space contradicts the view; a room's
// symmetry or a repeated object, the false consistent sets that outvote the truth in the inlier
// count (docs/training.md "Where RR is lost"), usually does. The check needs only a depth view in
// the cloud's own frame: a fragment's reference camera (3DMatch fragments and `gmf synth`'s are
// written in it), rendered from the cloud itself when no depth image is at hand.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "gmf/core/image.hpp"

namespace gmf::geometry {

struct FreeSpaceOptions {
    // A point more than this in front of the recorded surface is in seen-through space [m]: well
    // above the depth noise of a fused fragment (a few mm) and the 5 cm voxels it is checked at.
    double margin = 0.10;
    // The recorded surface is the nearest depth within ±window pixels: a point beside a depth edge
    // then meets the nearer side, so a correct alignment does not violate at silhouettes.
    int window = 2;
    void validate() const;  // throws InvalidArgument naming the field
};

// The depth a point is compared with: per pixel, the nearest valid depth within ±window pixels
// (0 where there is none). Computed once per view.
DepthImage nearest_surface(const DepthImage& depth, int window);

struct FreeSpaceCheck {
    std::size_t seen = 0;       // points that project onto a pixel with a surface
    std::size_t violating = 0;  // of those, the ones more than margin in front of it
    double violation() const { return seen ? double(violating) / double(seen) : 0.0; }
};

// `points_cam` in the camera's frame (x right, y down, z forward), `surface` from nearest_surface
// for a camera with intrinsics K (of the same size; InvalidArgument otherwise).
FreeSpaceCheck free_space_check(const std::vector<Eigen::Vector3d>& points_cam,
                                const DepthImage& surface, const PinholeIntrinsics& K,
                                const FreeSpaceOptions& options = {});

}  // namespace gmf::geometry
