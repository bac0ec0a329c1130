// SPDX-License-Identifier: MIT
#include "gmf/geometry/fpfh.hpp"

#include <open3d/geometry/KDTreeSearchParam.h>
#include <open3d/geometry/PointCloud.h>
#include <open3d/pipelines/registration/Feature.h>

#include <cmath>
#include <string>

#include "gmf/core/error.hpp"
#include "gmf/geometry/normals.hpp"
#include "gmf/geometry/voxel.hpp"

namespace gmf::geometry {
namespace {

void check_radius(double r, const char* field) {
    if (!(r > 0.0) || !std::isfinite(r)) {
        throw InvalidArgument(std::string("FPFHOptions.") + field + " = " + std::to_string(r) +
                              ": must be finite and > 0");
    }
}

void check_max_nn(int nn, const char* field) {
    if (nn < 3) {
        throw InvalidArgument(std::string("FPFHOptions.") + field + " = " + std::to_string(nn) +
                              ": must be >= 3");
    }
}

void check_cloud(const PointCloud& cloud, const char* what) {
    if (cloud.empty()) throw InvalidArgument(std::string(what) + ": the cloud is empty");
    try {
        validate_point_cloud(cloud, what);
    } catch (const FormatError& e) {
        throw InvalidArgument(e.what());
    }
}

}  // namespace

void FPFHOptions::validate() const {
    if (!(voxel_size >= 0.0) || !std::isfinite(voxel_size)) {
        throw InvalidArgument("FPFHOptions.voxel_size = " + std::to_string(voxel_size) +
                              ": must be finite and >= 0");
    }
    check_radius(normal_radius, "normal_radius");
    check_max_nn(normal_max_nn, "normal_max_nn");
    check_radius(feature_radius, "feature_radius");
    check_max_nn(feature_max_nn, "feature_max_nn");
}

Descriptors compute_fpfh(const PointCloud& cloud_with_normals, const FPFHOptions& options) {
    options.validate();
    check_cloud(cloud_with_normals, "compute_fpfh");
    if (!cloud_with_normals.has_normals()) {
        throw InvalidArgument("compute_fpfh: the cloud has no normals (call estimate_normals)");
    }
    open3d::geometry::PointCloud o3d;
    o3d.points_ = cloud_with_normals.points;
    o3d.normals_ = cloud_with_normals.normals;
    const auto feature = open3d::pipelines::registration::ComputeFPFHFeature(
        o3d,
        open3d::geometry::KDTreeSearchParamHybrid(options.feature_radius, options.feature_max_nn));
    // Open3D stores features column-major as 33 x N: column j is point j's histogram.
    const Eigen::MatrixXd& data = feature->data_;
    const Eigen::Index n = data.cols(), dim = data.rows();
    Descriptors out(n, dim);
    for (Eigen::Index j = 0; j < n; ++j) {
        double scale = 1.0;
        if (options.l2_normalize) {
            const double len = data.col(j).norm();
            scale = len > 0.0 ? 1.0 / len : 0.0;
        }
        out.row(j) = (data.col(j) * scale).cast<float>().transpose();
    }
    return out;
}

Keypoints fpfh_keypoints(const PointCloud& raw, const FPFHOptions& options) {
    options.validate();
    check_cloud(raw, "fpfh_keypoints");
    Keypoints kp;
    kp.cloud = options.voxel_size > 0.0 ? voxel_down_sample(raw, options.voxel_size) : raw;
    if (kp.cloud.size() < kMinKeypoints) {
        throw InvalidArgument("fpfh_keypoints: " + std::to_string(kp.cloud.size()) +
                              " keypoints after voxel downsampling at " +
                              std::to_string(options.voxel_size) + " m (from " +
                              std::to_string(raw.size()) + " points); need at least " +
                              std::to_string(kMinKeypoints));
    }
    NormalOptions normal_options;
    normal_options.radius = options.normal_radius;
    normal_options.max_nn = options.normal_max_nn;
    estimate_normals(kp.cloud, normal_options);
    kp.features = compute_fpfh(kp.cloud, options);
    return kp;
}

}  // namespace gmf::geometry
