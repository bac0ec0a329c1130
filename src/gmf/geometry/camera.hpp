// SPDX-License-Identifier: MIT
// Pinhole camera geometry between depth images and points. Pixel (x, y) has its centre at
// (u, v) = (x, y), the convention of 3DMatch's TSDF fusion, so a point back-projected from pixel
// (x, y) projects back to exactly (x, y).
#pragma once

#include <Eigen/Core>

#include "gmf/core/image.hpp"
#include "gmf/core/point_cloud.hpp"

namespace gmf::geometry {

// Points in the camera frame [m] of the valid depth pixels (0 < d, and d <= max_depth when
// max_depth > 0), visiting every `stride`-th pixel in x and y, in row-major order. Colours come
// from `color` (c / 255) when given. Throws InvalidArgument when stride < 1, max_depth < 0, the
// intrinsics are not for this image size or have fx, fy <= 0, or color's size differs from
// depth's (naming both sizes).
PointCloud back_project(const DepthImage& depth, const PinholeIntrinsics& K,
                        const ColorImage* color = nullptr, int stride = 1, double max_depth = 0.0);

// Pixel coordinates of camera-frame point p_cam. False (uv untouched) when z <= 0 or the point
// falls outside the image, i.e. outside [-0.5, width - 0.5) x [-0.5, height - 0.5).
bool project(const PinholeIntrinsics& K, const Eigen::Vector3d& p_cam, Eigen::Vector2d* uv);

}  // namespace gmf::geometry
