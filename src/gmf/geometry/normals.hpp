// SPDX-License-Identifier: MIT
// Surface normals by local PCA (the recipe of Open3D's EstimateNormals) with a deterministic sign.
#pragma once

#include <Eigen/Core>

#include "gmf/core/point_cloud.hpp"

namespace gmf::geometry {

struct NormalOptions {
    double radius = 0.10;  // neighbourhood radius, m (spec §6)
    int max_nn = 30;       // at most this many neighbours per point (spec §6)
    // PCA leaves the sign open; pointing every normal towards a viewpoint fixes it. 3DMatch
    // fragments are expressed in a camera frame (spec §6), so the origin is the sensor.
    Eigen::Vector3d orient_towards = Eigen::Vector3d::Zero();
    bool orient = true;  // false keeps whatever sign the eigen-solver produced

    // Throws InvalidArgument naming the field: radius finite > 0, max_nn >= 3, finite viewpoint.
    void validate() const;
};

// Replaces cloud.normals with unit normals, one per point: the eigenvector of the smallest
// eigenvalue of the covariance of the point's hybrid neighbourhood (the up to max_nn nearest points
// closer than radius, the point itself included), as Open3D's EstimateNormals computes it, then
// flipped to face orient_towards. Points with fewer than 3 neighbours, or whose neighbours all
// coincide, get (0, 0, 1) before orientation (Open3D's fallback). Our own code over nanoflann, in
// parallel; the result does not depend on the thread count. Non-finite points throw
// InvalidArgument; an empty cloud is left empty.
void estimate_normals(PointCloud& cloud, const NormalOptions& options = {});

namespace detail {
// The same recipe through Open3D's EstimateNormals + OrientNormalsTowardsCameraLocation: the
// reference the tests compare estimate_normals with, and the baseline of bench/gmf_bench.cpp.
void estimate_normals_open3d(PointCloud& cloud, const NormalOptions& options = {});
}  // namespace detail

}  // namespace gmf::geometry
