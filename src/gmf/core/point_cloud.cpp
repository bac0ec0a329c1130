// SPDX-License-Identifier: MIT
#include "gmf/core/point_cloud.hpp"

#include "gmf/core/error.hpp"

namespace gmf {

void validate_point_cloud(const PointCloud& cloud, const std::string& what) {
    const std::size_t n = cloud.points.size();
    if (!cloud.colors.empty() && cloud.colors.size() != n) {
        throw FormatError(what + ": " + std::to_string(cloud.colors.size()) + " colours for " +
                          std::to_string(n) + " points");
    }
    if (!cloud.normals.empty() && cloud.normals.size() != n) {
        throw FormatError(what + ": " + std::to_string(cloud.normals.size()) + " normals for " +
                          std::to_string(n) + " points");
    }
    for (std::size_t i = 0; i < n; ++i) {
        if (!cloud.points[i].allFinite()) {
            throw FormatError(what + ": point " + std::to_string(i) +
                              " has a non-finite coordinate (NaN or Inf)");
        }
    }
}

PointCloud transformed(const PointCloud& cloud, const Eigen::Matrix4d& T) {
    PointCloud out = cloud;
    const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
    const Eigen::Vector3d t = T.topRightCorner<3, 1>();
    for (auto& p : out.points) p = R * p + t;
    for (auto& n : out.normals) n = R * n;
    return out;
}

}  // namespace gmf
