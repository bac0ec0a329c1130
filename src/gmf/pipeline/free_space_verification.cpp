// SPDX-License-Identifier: MIT
#include "gmf/pipeline/free_space_verification.hpp"

#include <algorithm>
#include <cmath>

#include "gmf/core/error.hpp"
#include "gmf/core/transform.hpp"
#include "gmf/correspondence/labels.hpp"
#include "gmf/estimators/ransac.hpp"
#include "gmf/evaluation/metrics.hpp"
#include "gmf/geometry/camera.hpp"
#include "gmf/geometry/point_render.hpp"
#include "gmf/geometry/voxel.hpp"

namespace gmf::pipeline {

void FreeSpaceVerificationOptions::validate() const {
    check.validate();
    if (!std::isfinite(min_relative_inliers) || min_relative_inliers < 0 ||
        min_relative_inliers > 1) {
        throw InvalidArgument("FreeSpaceVerificationOptions.min_relative_inliers = " +
                              std::to_string(min_relative_inliers) + ": must be in [0, 1]");
    }
    if (!std::isfinite(voxel_size) || voxel_size <= 0) {
        throw InvalidArgument("FreeSpaceVerificationOptions.voxel_size = " +
                              std::to_string(voxel_size) + ": must be finite and > 0");
    }
    if (intrinsics.width < 1 || intrinsics.height < 1 || !(intrinsics.fx > 0) ||
        !(intrinsics.fy > 0)) {
        throw InvalidArgument(
            "FreeSpaceVerificationOptions.intrinsics: needs a size and fx, fy > 0");
    }
}

FreeSpaceView make_free_space_view(const PointCloud& cloud,
                                   const FreeSpaceVerificationOptions& options,
                                   const std::optional<ViewCamera>& camera) {
    options.validate();
    if (cloud.empty()) throw InvalidArgument("make_free_space_view: the cloud is empty");
    FreeSpaceView v;
    v.camera = camera ? *camera : ViewCamera{options.intrinsics, Eigen::Matrix4d::Identity()};
    std::size_t inside = 0;
    for (const Eigen::Vector3d& p : cloud.points) {
        Eigen::Vector2d uv;
        inside += geometry::project(v.camera.K, apply(v.camera.T_cam_cloud, p), &uv);
    }
    if (2 * inside <= cloud.size()) {
        v.reason = std::to_string(inside) + " of " + std::to_string(cloud.size()) +
                   " points in its reference camera's image: not a view of its own frame";
        return v;
    }
    geometry::PointRenderOptions render;
    render.intrinsics = v.camera.K;
    const DepthImage depth = geometry::render_points(cloud, v.camera.T_cam_cloud, render).depth;
    v.surface = geometry::nearest_surface(depth, options.check.window);
    v.points = geometry::voxel_down_sample(cloud, options.voxel_size).points;
    return v;
}

namespace {

bool free_space_same_alignment(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b, double max_deg,
                               double max_m) {
    return evaluation::rotation_error_deg(a.topLeftCorner<3, 3>(), b.topLeftCorner<3, 3>()) <
               max_deg &&
           evaluation::translation_error_m(a.topRightCorner<3, 1>(), b.topRightCorner<3, 1>()) <
               max_m;
}

// The share of `from`'s points that `T_to_from` puts into `to`'s seen-through space.
geometry::FreeSpaceCheck free_space_of(const FreeSpaceView& from, const FreeSpaceView& to,
                                       const Eigen::Matrix4d& T_to_from,
                                       const geometry::FreeSpaceOptions& options) {
    const Eigen::Matrix4d T_cam_from = to.camera.T_cam_cloud * T_to_from;
    std::vector<Eigen::Vector3d> in_cam;
    in_cam.reserve(from.points.size());
    for (const Eigen::Vector3d& p : from.points) in_cam.push_back(apply(T_cam_from, p));
    return geometry::free_space_check(in_cam, to.surface, to.camera.K, options);
}

}  // namespace

FreeSpaceVerification verify_free_space(const FreeSpaceView& src, const FreeSpaceView& tgt,
                                        const Correspondences& c,
                                        const FreeSpaceVerificationOptions& options,
                                        const estimators::SC2PCROptions& search,
                                        double inlier_threshold, int refine_iterations,
                                        estimators::RegistrationResult* estimate,
                                        const std::vector<estimators::SC2PCRHypothesis>* given) {
    options.validate();
    FreeSpaceVerification out;
    if (!src.usable() || !tgt.usable()) {
        out.skipped = "source " + (src.usable() ? std::string("usable") : src.reason) +
                      "; target " + (tgt.usable() ? std::string("usable") : tgt.reason);
        return out;
    }
    if (!estimate->valid) {
        out.skipped = "no valid estimate";
        return out;
    }
    // Candidate 0 is the estimate as it came; the others are refit as RANSAC's last step is.
    std::vector<estimators::RegistrationResult> candidates{*estimate};
    std::vector<estimators::SC2PCRHypothesis> hypotheses =
        given ? *given : estimators::sc2pcr_hypotheses(c, search);
    // Strongest first (seed order on ties, so the result does not depend on the sort).
    std::stable_sort(hypotheses.begin(), hypotheses.end(),
                     [](const auto& a, const auto& b) { return a.inliers > b.inliers; });
    const std::size_t most_raw = hypotheses.empty() ? 0 : hypotheses.front().inliers;
    std::vector<Eigen::Matrix4d> kept;
    for (const auto& h : hypotheses) {
        // Refits gain a few inliers, never the factor of two that a hypothesis this far below
        // the floor would need.
        if (double(h.inliers) < 0.5 * options.min_relative_inliers * double(most_raw)) break;
        // The seeds of one consistent set give nearly one transform: its strongest stands for
        // all (hundreds of seeds become a few dozen alignments to refit and check).
        const bool seen = std::any_of(kept.begin(), kept.end(), [&](const Eigen::Matrix4d& T) {
            return free_space_same_alignment(T, h.T_tgt_src, 2.0, 0.05);
        });
        if (seen) continue;
        kept.push_back(h.T_tgt_src);
        estimators::RegistrationResult r =
            estimators::refine_on_inliers(c, h.T_tgt_src, inlier_threshold, refine_iterations);
        if (r.valid) candidates.push_back(std::move(r));
    }
    // The refits' counts are at inlier_threshold already; the estimate's may be at its method's
    // own threshold, so it is counted again at this one.
    const std::vector<std::uint8_t> estimate_inliers =
        correspondence::inlier_labels(c, estimate->T_tgt_src, inlier_threshold);
    std::vector<std::size_t> counts{std::size_t(
        std::count(estimate_inliers.begin(), estimate_inliers.end(), std::uint8_t(1)))};
    for (std::size_t k = 1; k < candidates.size(); ++k) counts.push_back(candidates[k].num_inliers);
    const std::size_t best_count = *std::max_element(counts.begin(), counts.end());
    const auto violation = [&](const Eigen::Matrix4d& T) {
        return 0.5 * (free_space_of(src, tgt, T, options.check).violation() +
                      free_space_of(tgt, src, T.inverse(), options.check).violation());
    };
    out.estimate_violation = violation(candidates[0].T_tgt_src);
    std::optional<std::size_t> winner;
    double winner_violation = 0.0;
    for (std::size_t k = 0; k < candidates.size(); ++k) {
        if (double(counts[k]) < options.min_relative_inliers * double(best_count)) continue;
        const double v = k == 0 ? out.estimate_violation : violation(candidates[k].T_tgt_src);
        ++out.candidates;
        if (!winner || v < winner_violation ||
            (v == winner_violation && counts[k] > counts[*winner])) {
            winner = k;
            winner_violation = v;
        }
    }
    out.ran = true;  // the best count always competes, so there is a winner
    out.violation = winner_violation;
    // A winner in the estimate's basin (within 5° and 15 cm: the same alignment, refit otherwise)
    // leaves the estimate as its method made and refined it. On the real pairs such swaps only
    // traded a few inliers of F1 for noise in the violation.
    const bool same_alignment = free_space_same_alignment(candidates[*winner].T_tgt_src,
                                                          candidates[0].T_tgt_src, 5.0, 0.15);
    if (same_alignment) out.violation = out.estimate_violation;
    out.changed = *winner != 0 && !same_alignment;
    if (out.changed) {
        const estimators::RegistrationResult& w = candidates[*winner];
        estimate->T_tgt_src = w.T_tgt_src;
        estimate->inlier_mask = w.inlier_mask;
        estimate->num_inliers = w.num_inliers;
        estimate->selected =
            estimate->selected.empty() ? "free-space" : estimate->selected + "+free-space";
    }
    return out;
}

}  // namespace gmf::pipeline
