// SPDX-License-Identifier: MIT
// RANSAC over putative correspondences (Fischler & Bolles 1981) in the form Open3D uses for
// 3DMatch: 3-point samples, an edge-length-ratio prefilter
// (CorrespondenceCheckerBasedOnEdgeLength), Kabsch hypotheses, inlier-count score, adaptive stop,
// least-squares refit on the inliers. Unlike Open3D's, it draws from a seeded gmf::Rng and gives
// the same result for a seed on every run and for any number of OpenMP threads.
#pragma once

#include <cstdint>

#include "gmf/core/correspondences.hpp"
#include "gmf/estimators/registration_result.hpp"

namespace gmf::estimators {

struct RANSACOptions {
    int max_iterations = 50000;  // samples drawn at most (rejected samples count too)
    // Stop once P(at least one all-inlier sample) >= confidence for the best inlier ratio so far;
    // 1 disables the adaptive stop.
    double confidence = 0.999;
    double inlier_threshold = 0.10;  // m: inlier iff ||T p - q|| < this (3DMatch tau, spec §6)
    // A sample is scored only if, for each of its 3 edges, min(|p_a - p_b|, |q_a - q_b|) >=
    // ratio * max(...): a rigid motion keeps lengths, so unequal edges contain an outlier. 0 = off.
    double edge_length_ratio = 0.9;
    int refine_iterations = 5;  // least-squares refits on the inlier set of the best hypothesis
    std::uint64_t seed = 0;

    // Throws InvalidArgument naming the field and value.
    void validate() const;
};

// Invalid options or non-finite coordinates throw InvalidArgument. Fewer than 3 correspondences,
// a source or target set that is collinear or coincident as a whole, no sample passing the
// checks, or a best hypothesis with < 3 inliers return valid = false with the reason (and the
// identity with an all-zero mask, except in the last case, which keeps the hypothesis).
// inlier_mask/num_inliers are those of the returned T at inlier_threshold.
RegistrationResult ransac(const Correspondences& c, const RANSACOptions& options = {});

}  // namespace gmf::estimators
