// SPDX-License-Identifier: MIT
// Surface normals by local PCA (Open3D's EstimateNormals) with a deterministic sign.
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

// Replaces cloud.normals with unit normals, one per point. Points with fewer than 3 neighbours get
// Open3D's fallback (0, 0, 1) before orientation. Non-finite points throw InvalidArgument; an empty
// cloud is left empty.
void estimate_normals(PointCloud& cloud, const NormalOptions& options = {});

}  // namespace gmf::geometry
