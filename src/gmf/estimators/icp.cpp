// SPDX-License-Identifier: MIT
#include "gmf/estimators/icp.hpp"

#include <open3d/geometry/PointCloud.h>
#include <open3d/pipelines/registration/Registration.h>
#include <open3d/pipelines/registration/TransformationEstimation.h>

#include <cmath>
#include <string>

#include "gmf/core/error.hpp"
#include "gmf/core/transform.hpp"
#include "gmf/geometry/normals.hpp"

namespace gmf::estimators {
namespace {

// 3DMatch gt.log matrices are printed with 9 digits from float poses: their rotations are
// orthonormal only to ~1e-4 (det 0.99990 for redkitchen 0-6). Such an init is accepted and
// projected onto the nearest rotation; anything farther from rigid is an error.
constexpr double kInitRigidTol = 1e-3;

void check_cloud(const PointCloud& cloud, const char* what) {
    if (cloud.empty()) throw InvalidArgument(std::string("icp_refine: the ") + what + " is empty");
    try {
        validate_point_cloud(cloud, std::string("icp_refine: ") + what);
    } catch (const FormatError& e) {
        throw InvalidArgument(e.what());
    }
}

void check_positive(double v, const char* field) {
    if (!(v > 0.0) || !std::isfinite(v)) {
        throw InvalidArgument(std::string("ICPOptions.") + field + " = " + std::to_string(v) +
                              ": must be finite and > 0");
    }
}

}  // namespace

void ICPOptions::validate() const {
    check_positive(max_correspondence_distance, "max_correspondence_distance");
    check_positive(normal_radius, "normal_radius");
    if (max_iterations < 1) {
        throw InvalidArgument("ICPOptions.max_iterations = " + std::to_string(max_iterations) +
                              ": must be >= 1");
    }
    if (!(relative_fitness >= 0.0) || !(relative_rmse >= 0.0)) {
        throw InvalidArgument("ICPOptions.relative_fitness/relative_rmse: must be >= 0");
    }
    if (normal_max_nn < 3) {
        throw InvalidArgument("ICPOptions.normal_max_nn = " + std::to_string(normal_max_nn) +
                              ": must be >= 3");
    }
}

RegistrationResult icp_refine(const PointCloud& src, const PointCloud& tgt,
                              const Eigen::Matrix4d& init_T_tgt_src, const ICPOptions& options) {
    options.validate();
    check_cloud(src, "source");
    check_cloud(tgt, "target");
    if (!init_T_tgt_src.allFinite() || !is_rigid(init_T_tgt_src, kInitRigidTol)) {
        throw InvalidArgument("icp_refine: the initial transform is not rigid");
    }
    const Eigen::Matrix4d init = orthonormalized(init_T_tgt_src);
    namespace reg = open3d::pipelines::registration;
    open3d::geometry::PointCloud o3d_src, o3d_tgt;
    o3d_src.points_ = src.points;
    o3d_tgt.points_ = tgt.points;
    if (options.point_to_plane) {
        if (tgt.has_normals()) {
            o3d_tgt.normals_ = tgt.normals;
        } else {
            PointCloud with_normals;
            with_normals.points = tgt.points;
            geometry::NormalOptions normal_options;
            normal_options.radius = options.normal_radius;
            normal_options.max_nn = options.normal_max_nn;
            geometry::estimate_normals(with_normals, normal_options);
            o3d_tgt.normals_ = std::move(with_normals.normals);
        }
    }
    const reg::ICPConvergenceCriteria criteria(options.relative_fitness, options.relative_rmse,
                                               options.max_iterations);
    const reg::RegistrationResult r =
        options.point_to_plane
            ? reg::RegistrationICP(o3d_src, o3d_tgt, options.max_correspondence_distance, init,
                                   reg::TransformationEstimationPointToPlane(), criteria)
            : reg::RegistrationICP(o3d_src, o3d_tgt, options.max_correspondence_distance, init,
                                   reg::TransformationEstimationPointToPoint(false), criteria);
    RegistrationResult result;
    result.T_tgt_src = r.transformation_;
    result.num_inliers = r.correspondence_set_.size();
    if (result.num_inliers == 0) {
        result.reason = "icp_refine: no source point within " +
                        std::to_string(options.max_correspondence_distance) +
                        " m of the target at the initial transform";
        result.T_tgt_src = init;
        return result;
    }
    if (!result.T_tgt_src.allFinite()) {
        result.reason = "icp_refine: the optimisation diverged (non-finite transform)";
        result.T_tgt_src = init;
        return result;
    }
    result.valid = true;
    return result;
}

}  // namespace gmf::estimators
