// SPDX-License-Identifier: MIT
// The point cloud every area passes around. std::vector<Eigen::Vector3d> is the layout Open3D uses
// (and is memory-identical to a column-major 3xN matrix, see as_matrix()), so handing clouds to
// Open3D's FPFH/ICP costs one copy at most and no conversion code.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

namespace gmf {

struct PointCloud {
    std::vector<Eigen::Vector3d> points;   // metres
    std::vector<Eigen::Vector3d> colors;   // RGB in [0, 1]; empty or points.size()
    std::vector<Eigen::Vector3d> normals;  // unit length; empty or points.size()

    std::size_t size() const { return points.size(); }
    bool empty() const { return points.empty(); }
    bool has_colors() const { return !colors.empty(); }
    bool has_normals() const { return !normals.empty(); }

    // A zero-copy 3xN view of the points.
    Eigen::Map<const Eigen::Matrix3Xd> as_matrix() const {
        return {points.empty() ? nullptr : points.front().data(), 3,
                static_cast<Eigen::Index>(points.size())};
    }
};

// Throws FormatError naming `what` (a path or a description) when the cloud has a non-finite
// coordinate or an attribute array whose length differs from the number of points.
void validate_point_cloud(const PointCloud& cloud, const std::string& what);

// The point as a float32 file stores it. Written per scalar on purpose: g++ 12 -O3 folds Eigen's
// v.cast<float>().cast<double>() into the identity in some contexts (seen in the io tests).
inline Eigen::Vector3d rounded_to_float(const Eigen::Vector3d& v) {
    volatile float x = static_cast<float>(v.x()), y = static_cast<float>(v.y()),
                   z = static_cast<float>(v.z());
    return {double(x), double(y), double(z)};
}

// Returns the cloud with every point mapped by T (4x4, rigid); normals are rotated.
PointCloud transformed(const PointCloud& cloud, const Eigen::Matrix4d& T);

}  // namespace gmf
