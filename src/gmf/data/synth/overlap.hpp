// SPDX-License-Identifier: MIT
// Ground truth of a fragment pair: overlap ratio, the 3DMatch information matrix and whether the
// overlap holds repeated identical geometry.
//
// Overlap (the convention of 3DMatch/Predator's gt_overlap.log, radius 3 cm): with p_i = T p_j,
// ratio_j = fraction of bin-j points with a bin-i point within `radius`, ratio_i the converse,
// overlap = min(ratio_i, ratio_j) (the fraction of the larger fragment, the stricter reading).
#pragma once

#include <Eigen/Core>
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

// A pair is "repeated" when its overlap holds at least `min_points` points of some instance of a
// group while one of the two fragments also sees (with min_points) another instance of that
// group: structure-only matching can then pair one copy with another.
bool is_repeated_pair(const std::vector<RepeatedInstance>& instances,
                      const std::vector<int>& overlap_counts, const std::vector<int>& counts_i,
                      const std::vector<int>& counts_j, int min_points);

}  // namespace gmf::data::synth
