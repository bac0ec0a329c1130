// SPDX-License-Identifier: MIT
// Ground truth of a fragment pair: overlap ratio, the 3DMatch information matrix and how well
// repeated identical geometry explains the pair under a wrong transform.
//
// Overlap (the convention of 3DMatch/Predator's gt_overlap.log, radius 3 cm): with p_i = T p_j,
// ratio_j = fraction of bin-j points with a bin-i point within `radius`, ratio_i the converse,
// overlap = min(ratio_i, ratio_j) (the fraction of the larger fragment, the stricter reading).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "gmf/core/point_cloud.hpp"
#include "gmf/data/synth/scene.hpp"
#include "gmf/data/synth/neighbour_grid.hpp"

namespace gmf::data::synth {

using Matrix6d = Eigen::Matrix<double, 6, 6>;

struct PairOverlap {
    double ratio_i = 0.0;
    double ratio_j = 0.0;
    double overlap = 0.0;
    std::vector<std::size_t> overlap_i;  // indices of the bin-i points with a bin-j neighbour
};

// grid_i/grid_j hold cloud_i/cloud_j's points with the overlap radius (the same for both, else
// InvalidArgument); T_i_j maps bin j into bin i.
PairOverlap compute_overlap(const PointCloud& cloud_i, const NeighbourGrid& grid_i,
                            const PointCloud& cloud_j, const NeighbourGrid& grid_j,
                            const Eigen::Matrix4d& T_i_j);

// The 3DMatch toolbox's information matrix (ElasticReconstruction's ComputeInfo): for each point
// p (bin i frame) sum J^T J with J = [I3 | -2 [p]x], the Jacobian of T p with respect to
// (t, q_xyz), the translation and the vector part of a unit quaternion (3DMatch's error metric
// e^T info e / info(0,0) uses the same (t, -q_xyz)). Like the released gt.info files (whose
// info(0,0) never exceeds 5000), at most `max_points` points are used, evenly strided.
Matrix6d information_matrix(const std::vector<Eigen::Vector3d>& points,
                            std::size_t max_points = 5000);

// Number of points of `cloud` (posed by T_world_cloud) inside each repeated instance (+margin);
// `subset` restricts the count to those indices when non-null.
std::vector<int> instance_counts(const std::vector<RepeatedInstance>& instances,
                                 const PointCloud& cloud, const Eigen::Matrix4d& T_world_cloud,
                                 double margin, const std::vector<std::size_t>* subset = nullptr);

// 1 for the points of `cloud` (posed by T_world_cloud) off the room shell, 0 for those within
// `margin` of the floor, the ceiling or a wall (and what lies flat on them: baseboards, posters,
// door leaves). Shell points are the planes every descriptor confuses; the rest is the furniture
// that lets geometry tell places apart.
std::vector<std::uint8_t> furniture_mask(const Scene& scene, const PointCloud& cloud,
                                         const Eigen::Matrix4d& T_world_cloud, double margin);

// The strongest wrong answer repeated geometry offers a structure-only matcher. For copies a != b
// of one group with a seen by fragment j and b by fragment i (each with >= min_points points),
// the alias T' = T_cam_i^-1 A_ab T_world_j, where A_ab = pose_b pose_a^-1 moves copy a onto copy
// b, registers j's view of a onto i's view of b. Counting only the furniture points of j
// (mask_j = furniture_mask), `ratio` = (points with a fragment-i point within the grid radius
// under T') / (the same under the ground truth T_i_j, at least 1): >= 1 when the alias explains
// the furniture as well as the truth does. Without such copies (or with fewer than min_points
// alias-registered points) ratio is 0 and a = b = -1.
struct AliasOverlap {
    double ratio = 0.0;
    int a = -1;  // instance seen by j
    int b = -1;  // instance seen by i
    Eigen::Matrix4d T_i_j = Eigen::Matrix4d::Identity();  // the alias transform
};

AliasOverlap alias_overlap(const std::vector<RepeatedInstance>& instances,
                           const PointCloud& cloud_j, const std::vector<std::uint8_t>& mask_j,
                           const Eigen::Matrix4d& pose_j, const std::vector<int>& counts_j,
                           const NeighbourGrid& grid_i, const Eigen::Matrix4d& pose_i,
                           const std::vector<int>& counts_i, const Eigen::Matrix4d& T_i_j,
                           int min_points);

}  // namespace gmf::data::synth
