// SPDX-License-Identifier: MIT
// Registration of one pair of clouds, as the algorithm reads: descriptors -> putative
// correspondences -> an estimator chosen by name -> optional ICP refinement.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "gmf/core/correspondences.hpp"
#include "gmf/core/pair_views.hpp"
#include "gmf/core/point_cloud.hpp"
#include "gmf/core/rng.hpp"
#include "gmf/correspondence/matching.hpp"
#include "gmf/estimators/fgr.hpp"
#include "gmf/estimators/icp.hpp"
#include "gmf/estimators/ransac.hpp"
#include "gmf/estimators/registration_result.hpp"
#include "gmf/estimators/sc2pcr.hpp"
#include "gmf/geometry/fpfh.hpp"
#include "gmf/pipeline/free_space_verification.hpp"

namespace gmf::pipeline {

struct RegisterOptions {
    std::string method = "ransac";              // see method_names()
    geometry::FPFHOptions fpfh;                 // spec §6 defaults
    correspondence::MatchOptions match;         // NN, not mutual (spec §6)
    std::size_t max_correspondences = 0;        // 0: keep all; else sample this many (seeded)
    estimators::RANSACOptions ransac;           // 50k iterations, τ = 10 cm
    estimators::FGROptions fgr;
    // Its inlier threshold is ransac.inlier_threshold (one τ for every estimator).
    estimators::SC2PCROptions sc2pcr;
    // Beyond the paper: re-choose the estimate among SC²-PCR's hypotheses by the clouds' free
    // space (free_space_verification.hpp), before ICP. Off here (the methods' own forms);
    // `gmf register` turns it on for RGB-D fragments.
    FreeSpaceVerificationOptions free_space;
    bool icp = false;                           // refine the estimate with ICP on the full clouds
    estimators::ICPOptions icp_options;
    std::uint64_t seed = 0;                     // sampling and RANSAC
    // When set, it estimates the transform instead of `method`'s classical estimator, and
    // `method` is only its name (a learned backbone: pipeline::make_learned_estimator).
    estimators::CorrespondenceEstimator estimator;

    // The dataset's descriptor and estimator settings (spec §6), as Protocol::for_dataset gives
    // its thresholds: 3DMatch, 3DLoMatch and synthetic keep the defaults above; KITTI has FPFH at
    // a 0.3 m voxel (radii 0.6 / 1.5 m), τ = 0.6 m and SC²-PCR's refits at 1.2 m (its
    // authors' KITTI setting). InvalidArgument for other names.
    static RegisterOptions for_dataset(const std::string& name);
    // sc2pcr with the one τ (ransac.inlier_threshold): what `method` sc2pcr runs, and the
    // hypotheses free-space verification chooses among.
    estimators::SC2PCROptions sc2pcr_search() const;

    void validate() const;
};

// The classical estimators that `--method` accepts.
const std::vector<std::string>& method_names();

// Runs options.estimator, or else options.method, on putative correspondences. Throws
// InvalidArgument for an unknown method, or when the estimator needs images and `views` has
// none; expected failures (too few correspondences, degenerate geometry) come back as
// valid = false. When the method ran SC²-PCR's search (method sc2pcr, no estimator),
// `*sc2pcr_hypotheses` (when given) receives its hypotheses, for verify_free_space
// (free_space_verification.hpp); otherwise it is left empty.
estimators::RegistrationResult estimate_transform(
    const Correspondences& c, const RegisterOptions& options, const PairViews& views = {},
    std::optional<std::vector<estimators::SC2PCRHypothesis>>* sc2pcr_hypotheses = nullptr);

// Putative correspondences between two keypoint sets, sampled to max_correspondences if set.
Correspondences match_keypoints(const geometry::Keypoints& src, const geometry::Keypoints& tgt,
                                const RegisterOptions& options);

struct PairRegistration {
    Correspondences correspondences;
    estimators::RegistrationResult result;
    double descriptor_ms = 0.0;  // voxel + normals + FPFH, both clouds
    double matching_ms = 0.0;
    double estimation_ms = 0.0;  // estimator (+ free-space verification + ICP)
    FreeSpaceVerification free_space;  // ran = false unless options.free_space.enabled
};

// The whole pipeline on raw clouds; T_tgt_src in the result maps src into tgt (q ≈ R p + t).
// `views` are the clouds' camera images, for estimators that need them.
PairRegistration register_clouds(const PointCloud& src, const PointCloud& tgt,
                                 const RegisterOptions& options = {},
                                 const PairViews& views = {});

// The same from putative correspondences given by the caller (a `gmf match` file, another
// matcher's) instead of FPFH matches: the estimator, then ICP on the clouds when options.icp.
// descriptor_ms and matching_ms stay 0.
PairRegistration register_correspondences(Correspondences correspondences, const PointCloud& src,
                                          const PointCloud& tgt,
                                          const RegisterOptions& options = {},
                                          const PairViews& views = {});

}  // namespace gmf::pipeline
