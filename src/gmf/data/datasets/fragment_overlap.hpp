// SPDX-License-Identifier: MIT
// How much two fragments overlap under their ground-truth motion: the measure that puts a pair in
// 3DMatch (> 0.3) or 3DLoMatch (0.1 - 0.3), as build_fragments (rgbd_fragments.hpp) writes
// gt_overlap.log.
//
// Overlap of a pair with p_i = T_i_j p_j, after voxel-averaging both clouds at `voxel`:
// ratio_i = fraction of fragment i's points with a fragment-j point within `radius`, ratio_j the
// converse. The benchmark's overlap (gt_overlap.log, 3DMatch/3DLoMatch membership) is ratio_i:
// Predator's scripts/cal_overlap.py (which made 3DLoMatch) counts the points of the lower-index
// fragment at 1 cm voxels and 3 cm radius, as 3DMatch's getGtInfoLog.m divides by fragment i's
// size (1 cm grid average, 5 x 0.006 m threshold). Checked on the official redkitchen clouds 0 and
// 7: ratio_i 0.289, ratio_j 0.295, gt_overlap.log 0.2872. (The official 3DMatch gt.log is 3DMatch's
// own list, picked by its ratio >= 0.3, so it also holds pairs this overlap puts at 0.17-0.3; the
// official 3DLoMatch list is exactly 0.1 <= this overlap <= 0.3.)
#pragma once

#include <Eigen/Core>
#include <vector>

#include "gmf/core/point_cloud.hpp"
#include "gmf/data/synth/neighbour_grid.hpp"

namespace gmf::data {

struct FragmentOverlap {
    double ratio_i = 0.0;
    double ratio_j = 0.0;
};

// A fragment made ready for the measure once (voxel-averaged, with its neighbour grid), for a
// scene whose every pair is measured.
struct OverlapCloud {
    OverlapCloud(const PointCloud& cloud, double voxel, double radius);
    std::vector<Eigen::Vector3d> points;
    synth::NeighbourGrid grid;
};

FragmentOverlap fragment_overlap(const OverlapCloud& cloud_i, const OverlapCloud& cloud_j,
                                 const Eigen::Matrix4d& T_i_j);
FragmentOverlap fragment_overlap(const PointCloud& cloud_i, const PointCloud& cloud_j,
                                 const Eigen::Matrix4d& T_i_j, double voxel = 0.01,
                                 double radius = 0.03);

}  // namespace gmf::data
