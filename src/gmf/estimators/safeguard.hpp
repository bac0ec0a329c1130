// SPDX-License-Identifier: MIT
// The final selection of a learned method (issue 16 item 5), DGR (s.g)'s idea generalised: the
// learned solver's transform competes with a RANSAC whose samples follow the learned inlier
// probabilities (guided_ransac), with plain RANSAC and with SC²-PCR, by one criterion, the inlier count over
// all correspondences at τ after the same least-squares refit; the larger count wins. A wrong
// learned answer thus costs at most what RANSAC would have found; a right one is kept. Before it competes, the learned
// answer passes RANSAC's degeneracy test on the correspondences it selected (issue 21 item 3:
// 1000 copies of one row, or collinear rows, gave "valid" arbitrary rotations).
#pragma once

#include <string>
#include <vector>

#include "gmf/core/correspondences.hpp"
#include "gmf/estimators/ransac.hpp"
#include "gmf/estimators/registration_result.hpp"
#include "gmf/estimators/sc2pcr.hpp"

namespace gmf::estimators {

struct SafeguardOptions {
    // Both RANSACs: plain RANSAC runs with these options (seed included, so it is ransac(c,
    // options.ransac)), the guided one with a seed derived from it. inlier_threshold is also τ of
    // the criterion and of the learned candidate's refit, refine_iterations the refit's length,
    // uniform_fraction the guided run's share of uniform samples (ransac.hpp).
    RANSACOptions ransac;
    // SC²-PCR (sc2pcr.hpp) as a third candidate, seeded by its eigenvector and by the learned
    // probabilities; its inlier threshold is ransac.inlier_threshold. Off: the two RANSACs only.
    bool sc2pcr = true;
    SC2PCROptions sc2pcr_options;
    void validate() const;  // throws InvalidArgument naming the field
};

struct SafeguardResult {
    // The winner after the refit; registration.selected is "learned", "ransac" or "sc2pcr"
    // ("none", with valid = false and the reasons, when none gave a transform with 3 inliers);
    // registration.iterations counts both RANSACs' samples.
    RegistrationResult registration;
    // Each candidate's inlier count at τ after its refit (0 when it was no candidate):
    // ransac_inliers is the better of the plain (uniform_inliers) and guided runs.
    std::size_t learned_inliers = 0;
    std::size_t ransac_inliers = 0;
    std::size_t uniform_inliers = 0;
    std::size_t guided_inliers = 0;
    std::size_t sc2pcr_inliers = 0;  // 0 when it was off or found nothing
    // Why a candidate was out of the competition; empty when it took part.
    std::string learned_rejection;
    std::string ransac_rejection;
};

// The set a learned solver selected (its inlier mask, together with the correspondences its
// classifier calls inliers, probability > 0.5) tested as RANSAC tests the whole set: a coincident
// or collinear source or target side leaves the rotation undetermined. Returns the reason, or ""
// when the set fixes a rotation or has fewer than 3 rows (then the solver has already said so,
// or the inlier count speaks against it). `inlier_probabilities` may be empty (mask only).
std::string learned_selection_degeneracy(const Correspondences& c,
                                         const std::vector<std::uint8_t>& inlier_mask,
                                         const std::vector<double>& inlier_probabilities);

// `learned` is the learned solver's answer on `c` (T, valid, reason; its mask for the degeneracy
// test), `inlier_probabilities` its classifier's, one in [0, 1] per correspondence (the sampling
// weights). A tie keeps the learned answer. Throws InvalidArgument for invalid options, a
// probability count other than c.size(), or a probability outside [0, 1]; deterministic for
// options.ransac.seed and any thread count.
SafeguardResult safeguard(const Correspondences& c, const RegistrationResult& learned,
                          const std::vector<double>& inlier_probabilities,
                          const SafeguardOptions& options = {});

}  // namespace gmf::estimators
