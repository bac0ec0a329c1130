// SPDX-License-Identifier: MIT
// The final choice among hypotheses by free space (beyond the paper; docs/sc2pcr.md
// "Free-space verification"). The inlier count picks a consistent set of false matches over the
// truth on ~15% of 3DMatch-like pairs although SC²-PCR made a correct hypothesis (docs/training.md
// "Where RR is lost"). Each cloud's reference camera saw through the space in front of its
// surfaces, and a wrong alignment puts the other cloud there (geometry/free_space.hpp). So: the
// estimate and SC²-PCR's hypotheses on the same correspondences, each refit on its inliers,
// compete when they have at least half the best inlier count, and the one that violates the two
// views' free space least wins.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "gmf/core/correspondences.hpp"
#include "gmf/core/pair_views.hpp"
#include "gmf/core/point_cloud.hpp"
#include "gmf/estimators/registration_result.hpp"
#include "gmf/estimators/sc2pcr.hpp"
#include "gmf/geometry/free_space.hpp"

namespace gmf::pipeline {

struct FreeSpaceVerificationOptions {
    bool enabled = false;
    geometry::FreeSpaceOptions check;
    // A hypothesis competes with at least this share of the largest inlier count. Without the
    // floor a weak hypothesis that slides one cloud out of the other's view violates nothing and
    // wins (synthetic val set, 3DMatch-like RR: 80.9 with no floor, 83.5 at 0.3, 85.2 at 0.5,
    // 82.6 at 0.7, 77.4 at 0.9, against 77.4 for the count alone; docs/sc2pcr.md).
    double min_relative_inliers = 0.5;
    double voxel_size = 0.05;  // [m] the clouds are thinned to this before the check
    // The clouds' reference cameras where the views carry none: 3DMatch's Kinect (640 × 480,
    // f = 585, the principal point at the centre), whose rays `gmf synth`'s 320 × 240 cameras
    // (f = 292.5) share.
    PinholeIntrinsics intrinsics;
    void validate() const;  // throws InvalidArgument naming the field
};

// One cloud as the check sees it: its points thinned (cloud frame), and the nearest-surface view
// of its own depth rendered into its reference camera (geometry::nearest_surface). `reason` is
// non-empty when the cloud cannot be checked: most of its points are not in front of that
// camera and inside its image (a LiDAR scan, a fragment in a world frame).
struct FreeSpaceView {
    std::vector<Eigen::Vector3d> points;
    DepthImage surface;
    ViewCamera camera;
    std::string reason;
    bool usable() const { return reason.empty(); }
};

// `camera` from the pair's views when they carry one, else options.intrinsics in the cloud's
// own frame. Throws InvalidArgument for invalid options or an empty cloud.
FreeSpaceView make_free_space_view(const PointCloud& cloud,
                                   const FreeSpaceVerificationOptions& options,
                                   const std::optional<ViewCamera>& camera = std::nullopt);

struct FreeSpaceVerification {
    bool ran = false;
    std::string skipped;              // why it did not run (a view not usable, no valid estimate)
    std::size_t candidates = 0;       // hypotheses above the inlier floor, the estimate among them
    double estimate_violation = 0.0;  // the estimate's share of points in seen-through space
    double violation = 0.0;           // the winner's
    bool changed = false;             // a hypothesis other than the estimate won
};

// Re-chooses `*estimate` (the estimator's answer on `c`) as the header says; the estimate too
// competes only above the floor. Ties go to more inliers, then to the estimate. The winner comes
// back refit on its inliers at inlier_threshold (estimators::refine_on_inliers,
// `refine_iterations`), its mask over `c`; an estimate that wins is left as it was. `search` makes
// the SC²-PCR hypotheses (its inlier_threshold is used as given), unless `hypotheses` brings
// them: what estimators::sc2pcr_hypotheses(c, search) returns, e.g. from the estimate's own
// SC²-PCR run (estimators::sc2pcr's `hypotheses`), which saves the second search. Deterministic.
FreeSpaceVerification verify_free_space(
    const FreeSpaceView& src, const FreeSpaceView& tgt, const Correspondences& c,
    const FreeSpaceVerificationOptions& options, const estimators::SC2PCROptions& search,
    double inlier_threshold, int refine_iterations, estimators::RegistrationResult* estimate,
    const std::vector<estimators::SC2PCRHypothesis>* hypotheses = nullptr);

}  // namespace gmf::pipeline
