// SPDX-License-Identifier: MIT
#include "gmf/estimators/fgr.hpp"

#include <open3d/geometry/PointCloud.h>
#include <open3d/pipelines/registration/FastGlobalRegistration.h>
#include <open3d/pipelines/registration/Registration.h>
#include <open3d/utility/Random.h>

#include <algorithm>
#include <cmath>
#include <mutex>
#include <string>

#include "gmf/core/error.hpp"
#include "gmf/correspondence/labels.hpp"
#include "gmf/geometry/procrustes.hpp"

namespace gmf::estimators {
namespace {

// Open3D needs this many correspondences after its tuple test, else it returns the identity.
constexpr std::size_t kMinCorrespondences = 10;

std::mutex& open3d_random_mutex() {
    static std::mutex m;
    return m;
}

void check_positive(double v, const char* field) {
    if (!(v > 0.0) || !std::isfinite(v)) {
        throw InvalidArgument(std::string("FGROptions.") + field + " = " + std::to_string(v) +
                              ": must be finite and > 0");
    }
}

}  // namespace

void FGROptions::validate() const {
    if (!(division_factor > 1.0) || !std::isfinite(division_factor)) {
        throw InvalidArgument("FGROptions.division_factor = " + std::to_string(division_factor) +
                              ": must be finite and > 1");
    }
    check_positive(maximum_correspondence_distance, "maximum_correspondence_distance");
    check_positive(inlier_threshold, "inlier_threshold");
    if (iteration_number < 1) {
        throw InvalidArgument("FGROptions.iteration_number = " + std::to_string(iteration_number) +
                              ": must be >= 1");
    }
    if (!(tuple_scale > 0.0 && tuple_scale < 1.0)) {
        throw InvalidArgument("FGROptions.tuple_scale = " + std::to_string(tuple_scale) +
                              ": must be in (0, 1)");
    }
    if (maximum_tuple_count < 1) {
        throw InvalidArgument("FGROptions.maximum_tuple_count = " +
                              std::to_string(maximum_tuple_count) + ": must be >= 1");
    }
}

RegistrationResult fgr(const Correspondences& c, const FGROptions& options) {
    options.validate();
    validate_correspondences(c, "fgr");
    RegistrationResult result;
    const std::size_t n = c.size();
    result.inlier_mask.assign(n, 0);
    if (n < kMinCorrespondences) {
        result.reason = "fgr: " + std::to_string(n) + " correspondences; need at least " +
                        std::to_string(kMinCorrespondences);
        return result;
    }
    // Correspondence i pairs point i of each side, so duplicated keypoints need no bookkeeping.
    open3d::geometry::PointCloud src, tgt;
    src.points_ = c.src;
    tgt.points_ = c.tgt;
    double spread = 0.0;
    const Eigen::Vector3d ms = src.GetCenter(), mt = tgt.GetCenter();
    for (std::size_t i = 0; i < n; ++i) {
        spread = std::max({spread, (c.src[i] - ms).norm(), (c.tgt[i] - mt).norm()});
    }
    if (!(spread > 0.0)) {
        result.reason = "fgr: all points coincide";
        return result;
    }
    // Open3D would return some rotation about the line for collinear input, and call it a fit.
    std::string degenerate = geometry::point_set_degeneracy(c.src, "source");
    if (degenerate.empty()) degenerate = geometry::point_set_degeneracy(c.tgt, "target");
    if (!degenerate.empty()) {
        result.reason = "fgr: all " + degenerate + " (the rotation is undetermined)";
        return result;
    }
    open3d::pipelines::registration::CorrespondenceSet pairs(n);
    for (std::size_t i = 0; i < n; ++i) pairs[i] = Eigen::Vector2i(int(i), int(i));
    const open3d::pipelines::registration::FastGlobalRegistrationOption o3d_options(
        options.division_factor, options.use_absolute_scale, options.decrease_mu,
        options.maximum_correspondence_distance, options.iteration_number, options.tuple_scale,
        options.maximum_tuple_count, options.tuple_test);
    Eigen::Matrix4d T;
    {
        std::lock_guard<std::mutex> lock(open3d_random_mutex());
        open3d::utility::random::Seed(int(options.seed % 2147483648ULL));
        T = open3d::pipelines::registration::FastGlobalRegistrationBasedOnCorrespondence(
                src, tgt, pairs, o3d_options)
                .transformation_;
    }
    result.T_tgt_src = T;
    result.iterations = options.iteration_number;
    result.inlier_mask = correspondence::inlier_labels(c, T, options.inlier_threshold);
    result.num_inliers =
        std::size_t(std::count(result.inlier_mask.begin(), result.inlier_mask.end(), 1));
    if (!T.allFinite()) {
        result.reason = "fgr: the optimisation diverged (non-finite transform)";
        result.T_tgt_src.setIdentity();
        return result;
    }
    if (result.num_inliers < 3) {
        result.reason = "fgr: the estimate has " + std::to_string(result.num_inliers) +
                        " inliers at " + std::to_string(options.inlier_threshold) +
                        " m; need at least 3";
        return result;
    }
    result.valid = true;
    return result;
}

}  // namespace gmf::estimators
