// SPDX-License-Identifier: MIT
#include "gmf/io/detail/cloud_check.hpp"

#include <algorithm>
#include <cfloat>
#include <cmath>

#include "gmf/core/error.hpp"

namespace gmf::io::detail {

void check_cloud_for_writing(const PointCloud& cloud, const std::string& name, bool float32) {
    const std::size_t n = cloud.points.size();
    const auto fail = [&](const std::string& what) {
        throw InvalidArgument(name + ": cannot write: " + what);
    };
    if (!cloud.colors.empty() && cloud.colors.size() != n) {
        fail(std::to_string(cloud.colors.size()) + " colours for " + std::to_string(n) + " points");
    }
    if (!cloud.normals.empty() && cloud.normals.size() != n) {
        fail(std::to_string(cloud.normals.size()) + " normals for " + std::to_string(n) +
             " points");
    }
    for (std::size_t i = 0; i < n; ++i) {
        const Eigen::Vector3d& p = cloud.points[i];
        if (!p.allFinite()) fail("point " + std::to_string(i) + " is not finite");
        if (float32 && p.cwiseAbs().maxCoeff() > double(FLT_MAX)) {
            fail("point " + std::to_string(i) + " does not fit float32");
        }
        // Normals are always written as float32.
        if (!cloud.normals.empty() &&
            !(cloud.normals[i].allFinite() &&
              cloud.normals[i].cwiseAbs().maxCoeff() <= double(FLT_MAX))) {
            fail("normal " + std::to_string(i) + " is not finite in float32");
        }
        if (!cloud.colors.empty()) {
            const Eigen::Vector3d& c = cloud.colors[i];
            if (!(c.minCoeff() >= 0.0 && c.maxCoeff() <= 1.0)) {
                fail("colour " + std::to_string(i) + " is outside [0, 1]");
            }
        }
    }
}

unsigned char color_to_u8(double c) {
    return static_cast<unsigned char>(std::lround(std::clamp(c, 0.0, 1.0) * 255.0));
}

}  // namespace gmf::io::detail
