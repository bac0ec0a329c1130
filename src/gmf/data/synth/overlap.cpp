// SPDX-License-Identifier: MIT
#include "gmf/data/synth/overlap.hpp"

#include <algorithm>
#include <string>

#include "gmf/core/error.hpp"
#include "gmf/core/transform.hpp"

namespace gmf::data::synth {

namespace {

// Fraction of `from` points (mapped by T) with a `to` point within radius; the indices of those
// points when `hits` is non-null.
double covered(const PointCloud& from, const NeighbourGrid& to, const Eigen::Matrix4d& T,
               std::vector<std::size_t>* hits) {
    if (from.empty() || to.size() == 0) return 0.0;
    std::size_t n = 0;
    for (std::size_t k = 0; k < from.size(); ++k) {
        if (to.has_neighbour(apply(T, from.points[k]))) {
            ++n;
            if (hits) hits->push_back(k);
        }
    }
    return double(n) / double(from.size());
}

}  // namespace

PairOverlap compute_overlap(const PointCloud& cloud_i, const NeighbourGrid& grid_i,
                            const PointCloud& cloud_j, const NeighbourGrid& grid_j,
                            const Eigen::Matrix4d& T_i_j) {
    if (grid_i.radius() != grid_j.radius())
        throw InvalidArgument("compute_overlap: the grids' radii differ (" +
                              std::to_string(grid_i.radius()) + " vs " +
                              std::to_string(grid_j.radius()) + " m)");
    PairOverlap o;
    o.ratio_j = covered(cloud_j, grid_i, T_i_j, nullptr);
    o.ratio_i = covered(cloud_i, grid_j, inverse_rigid(T_i_j), &o.overlap_i);
    o.overlap = std::min(o.ratio_i, o.ratio_j);
    return o;
}

Matrix6d information_matrix(const std::vector<Eigen::Vector3d>& points, std::size_t max_points) {
    Matrix6d info = Matrix6d::Zero();
    const std::size_t n = points.size(), m = std::min(n, max_points);
    for (std::size_t k = 0; k < m; ++k) {
        const Eigen::Vector3d& p = points[k * n / m];
        Eigen::Matrix<double, 3, 6> J;
        J.leftCols<3>().setIdentity();
        // A small rotation with quaternion vector part q moves p by 2 q x p = -2 [p]x q.
        J.rightCols<3>() << 0, 2 * p.z(), -2 * p.y(), -2 * p.z(), 0, 2 * p.x(), 2 * p.y(),
            -2 * p.x(), 0;
        info += J.transpose() * J;
    }
    return info;
}

std::vector<int> instance_counts(const std::vector<RepeatedInstance>& instances,
                                 const PointCloud& cloud, const Eigen::Matrix4d& T_world_cloud,
                                 double margin, const std::vector<std::size_t>* subset) {
    std::vector<int> counts(instances.size(), 0);
    auto visit = [&](std::size_t k) {
        const Eigen::Vector3d p = apply(T_world_cloud, cloud.points[k]);
        for (std::size_t g = 0; g < instances.size(); ++g) {
            if (instances[g].contains(p, margin)) ++counts[g];
        }
    };
    if (subset) {
        for (std::size_t k : *subset) visit(k);
    } else {
        for (std::size_t k = 0; k < cloud.size(); ++k) visit(k);
    }
    return counts;
}

std::vector<std::uint8_t> furniture_mask(const Scene& scene, const PointCloud& cloud,
                                         const Eigen::Matrix4d& T_world_cloud, double margin) {
    std::vector<std::uint8_t> mask(cloud.size(), 1);
    const auto& o = scene.outline;
    for (std::size_t k = 0; k < cloud.size(); ++k) {
        const Eigen::Vector3d p = apply(T_world_cloud, cloud.points[k]);
        if (p.z() < margin || p.z() > scene.ceiling - margin) {
            mask[k] = 0;
            continue;
        }
        for (std::size_t w = 0; w < o.size(); ++w) {
            const Eigen::Vector2d a = o[w], d = o[(w + 1) % o.size()] - a;
            const double t = std::clamp((p.head<2>() - a).dot(d) / d.squaredNorm(), 0.0, 1.0);
            if ((a + t * d - p.head<2>()).norm() < margin) {
                mask[k] = 0;
                break;
            }
        }
    }
    return mask;
}

AliasOverlap alias_overlap(const std::vector<RepeatedInstance>& instances,
                           const PointCloud& cloud_j, const std::vector<std::uint8_t>& mask_j,
                           const Eigen::Matrix4d& pose_j, const std::vector<int>& counts_j,
                           const NeighbourGrid& grid_i, const Eigen::Matrix4d& pose_i,
                           const std::vector<int>& counts_i, const Eigen::Matrix4d& T_i_j,
                           int min_points) {
    if (mask_j.size() != cloud_j.size())
        throw InvalidArgument("alias_overlap: mask of " + std::to_string(mask_j.size()) +
                              " entries for a cloud of " + std::to_string(cloud_j.size()));
    auto registered = [&](const Eigen::Matrix4d& T) {
        std::size_t n = 0;
        for (std::size_t k = 0; k < cloud_j.size(); ++k) {
            if (mask_j[k] && grid_i.has_neighbour(apply(T, cloud_j.points[k]))) ++n;
        }
        return n;
    };
    AliasOverlap best;
    std::size_t truth = 0;
    bool have_truth = false;
    const Eigen::Matrix4d inv_pose_i = inverse_rigid(pose_i);
    for (std::size_t a = 0; a < instances.size(); ++a) {
        if (counts_j[a] < min_points) continue;
        for (std::size_t b = 0; b < instances.size(); ++b) {
            if (b == a || instances[b].group != instances[a].group || counts_i[b] < min_points)
                continue;
            const Eigen::Matrix4d A = (instances[b].pose * instances[a].pose.inverse()).matrix();
            const Eigen::Matrix4d T = inv_pose_i * A * pose_j;
            const std::size_t n = registered(T);
            if (n < std::size_t(min_points)) continue;
            if (!have_truth) {
                truth = std::max<std::size_t>(1, registered(T_i_j));
                have_truth = true;
            }
            const double ratio = double(n) / double(truth);
            if (ratio > best.ratio) best = {ratio, int(a), int(b), T};
        }
    }
    return best;
}

}  // namespace gmf::data::synth
