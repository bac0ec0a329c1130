// SPDX-License-Identifier: MIT
#include "gmf/data/datasets/fragment_overlap.hpp"

#include <Eigen/LU>  // inverse

#include "gmf/geometry/voxel.hpp"

namespace gmf::data {

namespace {

double share_with_neighbour(const std::vector<Eigen::Vector3d>& query, const Eigen::Matrix4d& T,
                            const synth::NeighbourGrid& grid) {
    if (query.empty()) return 0.0;
    const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
    const Eigen::Vector3d t = T.topRightCorner<3, 1>();
    std::size_t hits = 0;
    for (const auto& p : query) hits += grid.has_neighbour(R * p + t) ? 1 : 0;
    return double(hits) / double(query.size());
}

}  // namespace

OverlapCloud::OverlapCloud(const PointCloud& cloud, double voxel, double radius)
    : points(geometry::voxel_down_sample(cloud, voxel).points), grid(points, radius) {}

FragmentOverlap fragment_overlap(const OverlapCloud& cloud_i, const OverlapCloud& cloud_j,
                                 const Eigen::Matrix4d& T_i_j) {
    // The general inverse, not R^T: real 7-Scenes rotations are off orthonormal by up to 2e-4,
    // and 3DMatch's getGtInfoLog.m relates poses with inv().
    return {share_with_neighbour(cloud_i.points, T_i_j.inverse(), cloud_j.grid),
            share_with_neighbour(cloud_j.points, T_i_j, cloud_i.grid)};
}

FragmentOverlap fragment_overlap(const PointCloud& cloud_i, const PointCloud& cloud_j,
                                 const Eigen::Matrix4d& T_i_j, double voxel, double radius) {
    return fragment_overlap(OverlapCloud(cloud_i, voxel, radius),
                            OverlapCloud(cloud_j, voxel, radius), T_i_j);
}

}  // namespace gmf::data
