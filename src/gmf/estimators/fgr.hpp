// SPDX-License-Identifier: MIT
// Fast Global Registration (Zhou, Park, Koltun 2016) on gmf correspondences, via Open3D's
// FastGlobalRegistrationBasedOnCorrespondence.
#pragma once

#include <cstdint>

#include "gmf/core/correspondences.hpp"
#include "gmf/estimators/registration_result.hpp"

namespace gmf::estimators {

// Defaults are Open3D's FastGlobalRegistrationOption (the reference setting of
// docs/toolchain.md §4).
struct FGROptions {
    double division_factor = 1.4;     // graduated non-convexity: mu /= this every 4 iterations
    bool use_absolute_scale = false;  // false: distances relative to the clouds' radius
    bool decrease_mu = true;
    double maximum_correspondence_distance = 0.025;  // final mu (relative unless absolute scale)
    int iteration_number = 64;
    double tuple_scale = 0.95;  // tuple test: edge ratios within [scale, 1/scale]
    int maximum_tuple_count = 1000;
    bool tuple_test = true;          // draw random triples and keep only length-consistent ones
    double inlier_threshold = 0.10;  // m, for the returned inlier mask (not used by FGR itself)
    // Open3D's tuple test draws from its global engine; fgr() seeds it with this (mod 2^31) under
    // a lock, so a seed gives one result. Calls to fgr() therefore run one at a time.
    std::uint64_t seed = 0;

    // Throws InvalidArgument naming the field and value.
    void validate() const;
};

// Fewer than 10 correspondences (Open3D would silently return the identity), all points
// coincident, a collinear source or target set (Open3D would return an arbitrary rotation about
// the line), or fewer than 3 inliers of the estimate return valid = false with the reason.
// Non-finite coordinates throw InvalidArgument. iterations is iteration_number (Open3D runs them
// all).
RegistrationResult fgr(const Correspondences& c, const FGROptions& options = {});

}  // namespace gmf::estimators
