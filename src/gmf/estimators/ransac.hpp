// SPDX-License-Identifier: MIT
// RANSAC over putative correspondences (Fischler & Bolles 1981) in the form Open3D uses for
// 3DMatch: 3-point samples, an edge-length-ratio prefilter
// (CorrespondenceCheckerBasedOnEdgeLength), Kabsch hypotheses, inlier-count score, adaptive stop,
// least-squares refit on the inliers. Unlike Open3D's, it draws from a seeded gmf::Rng and gives
// the same result for a seed on every run and for any number of OpenMP threads.
// guided_ransac draws its samples in proportion to per-correspondence weights (a learned
// classifier's inlier probabilities), mixed with uniform samples.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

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
    // guided_ransac only: the share of samples drawn uniformly, the rest in proportion to the
    // weights. Weights can be wrong (an untrained or out-of-domain model); with a share f of
    // uniform samples an all-inlier sample is at least f times as likely as in plain RANSAC, so a
    // guided run needs at most 1/f times the samples plain RANSAC needs at any inlier ratio (2x
    // at 0.5). Good weights cost little: the adaptive stop counts the weighted samples' odds too.
    double uniform_fraction = 0.5;

    // Throws InvalidArgument naming the field and value.
    void validate() const;
};

// Invalid options or non-finite coordinates throw InvalidArgument. Fewer than 3 correspondences,
// a source or target set that is collinear or coincident as a whole, no sample passing the
// checks, or a best hypothesis with < 3 inliers return valid = false with the reason (and the
// identity with an all-zero mask, except in the last case, which keeps the hypothesis).
// inlier_mask/num_inliers are those of the returned T at inlier_threshold.
RegistrationResult ransac(const Correspondences& c, const RANSACOptions& options = {});

// RANSAC whose samples are drawn, with probability 1 - options.uniform_fraction, in proportion to
// `sampling_weights` (one finite weight >= 0 per correspondence, any scale; otherwise
// InvalidArgument naming the first bad one), else uniformly. The adaptive stop uses the chance
// that a sample of this mixture is all-inlier for the best inlier set so far, so confident and
// right weights stop it after the first block of samples. Weights with fewer than 3 positive
// entries cannot give a distinct triple and are ignored (plain uniform sampling). Same
// determinism and results contract as ransac().
RegistrationResult guided_ransac(const Correspondences& c,
                                 const std::vector<double>& sampling_weights,
                                 const RANSACOptions& options = {});

// RANSAC's last step, shared with the safeguard: the inliers of T at inlier_threshold, then up to
// `iterations` least-squares refits on them, each kept unless it loses support. Fills T_tgt_src,
// inlier_mask, num_inliers; valid iff at least 3 inliers (reason left to the caller).
RegistrationResult refine_on_inliers(const Correspondences& c, const Eigen::Matrix4d& T,
                                     double inlier_threshold, int iterations);

}  // namespace gmf::estimators
