// SPDX-License-Identifier: MIT
// Voxel-grid downsampling (spec §6: FPFH keypoints at voxel 0.05 m, KITTI 0.3 m).
#pragma once

#include "gmf/core/point_cloud.hpp"

namespace gmf::geometry {

// One point per occupied voxel: the centroid of its points; colours are averaged, normals are
// averaged and renormalised. The grid starts half a voxel below the cloud's minimum corner
// (Open3D's convention, so keypoint counts agree with Open3D's VoxelDownSample). Output order is
// the voxels' integer coordinates (x, then y, then z) ascending: the same on every run, platform
// and thread count, unlike a hash-map order. voxel_size (m) must be finite and > 0; a non-finite
// point throws InvalidArgument. An empty cloud gives an empty cloud.
PointCloud voxel_down_sample(const PointCloud& cloud, double voxel_size);

}  // namespace gmf::geometry
