// SPDX-License-Identifier: MIT
// ICP refinement of a coarse estimate (Open3D RegistrationICP): point-to-plane by default, as in
// the 3DMatch/KITTI pipelines that refine RANSAC/FGR output.
#pragma once

#include <Eigen/Core>

#include "gmf/core/point_cloud.hpp"
#include "gmf/estimators/registration_result.hpp"

namespace gmf::estimators {

struct ICPOptions {
    double max_correspondence_distance = 0.05;  // m: pairs farther apart are ignored
    int max_iterations = 30;
    bool point_to_plane = true;      // needs target normals; estimated on a copy when absent
    double relative_fitness = 1e-6;  // stop when fitness changes less (Open3D's default)
    double relative_rmse = 1e-6;     // stop when the inlier RMSE changes less (Open3D's default)
    // Normal estimation for a target without normals (point-to-plane only): spec §6 values; use
    // about 2-3 voxels for coarser clouds (KITTI).
    double normal_radius = 0.10;  // m
    int normal_max_nn = 30;

    // Throws InvalidArgument naming the field and value.
    void validate() const;
};

// Refines init_T_tgt_src (source points -> target frame, as Open3D's RegistrationICP). The init
// is projected onto the nearest rigid transform first, so the slightly non-orthonormal matrices
// of 3DMatch's gt.log (~1e-4) are accepted. Empty or non-finite clouds and an init that is not
// rigid within 1e-3 throw InvalidArgument.
// num_inliers = source points with a target point within max_correspondence_distance at the final
// T; no such point returns valid = false. inlier_mask stays empty (ICP has no input
// correspondences), and iterations is 0: Open3D 0.16 does not report how many it ran.
RegistrationResult icp_refine(const PointCloud& src, const PointCloud& tgt,
                              const Eigen::Matrix4d& init_T_tgt_src,
                              const ICPOptions& options = {});

}  // namespace gmf::estimators
