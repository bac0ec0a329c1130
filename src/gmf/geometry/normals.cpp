// SPDX-License-Identifier: MIT
#include "gmf/geometry/normals.hpp"

#include <open3d/geometry/KDTreeSearchParam.h>
#include <open3d/geometry/PointCloud.h>

#include <cmath>
#include <string>

#include "gmf/core/error.hpp"

namespace gmf::geometry {

void NormalOptions::validate() const {
    if (!(radius > 0.0) || !std::isfinite(radius)) {
        throw InvalidArgument("NormalOptions.radius = " + std::to_string(radius) +
                              ": must be finite and > 0");
    }
    if (max_nn < 3) {
        throw InvalidArgument("NormalOptions.max_nn = " + std::to_string(max_nn) +
                              ": must be >= 3 (a plane needs 3 points)");
    }
    if (!orient_towards.allFinite()) {
        throw InvalidArgument("NormalOptions.orient_towards: must be finite");
    }
}

void estimate_normals(PointCloud& cloud, const NormalOptions& options) {
    options.validate();
    try {
        validate_point_cloud(cloud, "estimate_normals: input cloud");
    } catch (const FormatError& e) {
        throw InvalidArgument(e.what());
    }
    if (cloud.empty()) {
        cloud.normals.clear();
        return;
    }
    open3d::geometry::PointCloud o3d;
    o3d.points_ = cloud.points;
    // Open3D would orient new normals like existing ones; starting without any keeps the result a
    // function of the points alone.
    o3d.EstimateNormals(open3d::geometry::KDTreeSearchParamHybrid(options.radius, options.max_nn));
    if (options.orient) o3d.OrientNormalsTowardsCameraLocation(options.orient_towards);
    cloud.normals = std::move(o3d.normals_);
    for (auto& n : cloud.normals) {
        const double len = n.norm();
        // Open3D's fast eigen-solver is unit length only to its own round-off; renormalise so
        // dot products downstream (FPFH angles, orientation tests) see 1 to double precision.
        n = len > 0.0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d(0.0, 0.0, 1.0);
    }
}

}  // namespace gmf::geometry
