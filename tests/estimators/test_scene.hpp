// SPDX-License-Identifier: MIT
// Shared helpers of the geometry/correspondence/estimator tests: a seeded synthetic indoor scene
// (surfaces with distinct local shape, so FPFH has something to describe), random rigid motions,
// the spec §6 error measures, and a reader for the 4x4 text matrices of the real-data folders.
#pragma once

#include <Eigen/Geometry>
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "gmf/core/correspondences.hpp"
#include "gmf/core/point_cloud.hpp"
#include "gmf/core/rng.hpp"
#include "gmf/core/transform.hpp"
#include "gmf/geometry/kdtree.hpp"
#include "gmf/io/correspondence_file.hpp"

namespace gmf::test {

inline Eigen::Vector3d random_unit(Rng& rng) {
    Eigen::Vector3d v(rng.normal(), rng.normal(), rng.normal());
    return v.normalized();
}

// Rotation by a uniformly random axis and an angle in [0, max_angle] rad; translation uniform in
// [-max_t, max_t]^3 m.
inline Eigen::Matrix4d random_rigid(Rng& rng, double max_angle, double max_t) {
    const Eigen::Matrix3d R =
        Eigen::AngleAxisd(rng.uniform(0.0, max_angle), random_unit(rng)).toRotationMatrix();
    const Eigen::Vector3d t(rng.uniform(-max_t, max_t), rng.uniform(-max_t, max_t),
                            rng.uniform(-max_t, max_t));
    return make_transform(R, t);
}

// `n` points uniform in the box [lo, hi], coordinates drawn x, y, z in turn from Rng(seed).
inline std::vector<Eigen::Vector3d> uniform_points(std::uint64_t seed, std::size_t n,
                                                   const Eigen::Vector3d& lo,
                                                   const Eigen::Vector3d& hi) {
    Rng rng(seed);
    std::vector<Eigen::Vector3d> points(n);
    for (auto& p : points) {
        for (int k = 0; k < 3; ++k) p[k] = rng.uniform(lo[k], hi[k]);
    }
    return points;
}

// Points sampled on a floor, two walls, a box, a sphere and a cylinder (about 3 x 3 x 1.5 m),
// `n` points in all, with optional Gaussian noise (m). Deterministic for a seed.
inline PointCloud make_scene(std::uint64_t seed, std::size_t n, double noise = 0.0) {
    Rng rng(seed);
    PointCloud cloud;
    cloud.points.reserve(n);
    cloud.colors.reserve(n);
    for (std::size_t i = 0; i < n; ++i) {
        const double pick = rng.uniform();
        Eigen::Vector3d p;
        Eigen::Vector3d colour(0.5, 0.5, 0.5);
        if (pick < 0.30) {  // floor z = 0
            p = {rng.uniform(0.0, 3.0), rng.uniform(0.0, 3.0), 0.0};
            colour = {0.6, 0.5, 0.4};
        } else if (pick < 0.45) {  // wall x = 0
            p = {0.0, rng.uniform(0.0, 3.0), rng.uniform(0.0, 1.5)};
            colour = {0.9, 0.9, 0.8};
        } else if (pick < 0.55) {  // wall y = 3
            p = {rng.uniform(0.0, 3.0), 3.0, rng.uniform(0.0, 1.5)};
            colour = {0.8, 0.9, 0.9};
        } else if (pick < 0.72) {  // box [0.5,1.1] x [0.4,0.8] x [0,0.7], five faces
            const int face = int(rng.index(5));
            const double u = rng.uniform(), v = rng.uniform();
            switch (face) {
                case 0:
                    p = {0.5, 0.4 + 0.4 * u, 0.7 * v};
                    break;
                case 1:
                    p = {1.1, 0.4 + 0.4 * u, 0.7 * v};
                    break;
                case 2:
                    p = {0.5 + 0.6 * u, 0.4, 0.7 * v};
                    break;
                case 3:
                    p = {0.5 + 0.6 * u, 0.8, 0.7 * v};
                    break;
                default:
                    p = {0.5 + 0.6 * u, 0.4 + 0.4 * v, 0.7};
                    break;
            }
            colour = {0.8, 0.2, 0.2};
        } else if (pick < 0.87) {  // sphere centre (2, 1.2, 0.4), r 0.35
            Eigen::Vector3d d = random_unit(rng);
            if (d.z() < -0.6) d.z() = -d.z();
            p = Eigen::Vector3d(2.0, 1.2, 0.4) + 0.35 * d;
            colour = {0.2, 0.7, 0.2};
        } else {  // vertical cylinder axis (1.2, 2.2), r 0.2, height 1.0
            const double a = rng.uniform(0.0, 2.0 * M_PI);
            p = {1.2 + 0.2 * std::cos(a), 2.2 + 0.2 * std::sin(a), rng.uniform(0.0, 1.0)};
            colour = {0.2, 0.2, 0.8};
        }
        if (noise > 0.0) p += Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal()) * noise;
        cloud.points.push_back(p);
        cloud.colors.push_back(colour);
    }
    return cloud;
}

// `n_in` exact inliers (q = T p + optional noise) among `n` correspondences; the rest pair random
// scene points. Inliers first.
inline Correspondences make_correspondences(std::uint64_t seed, std::size_t n, std::size_t n_in,
                                            const Eigen::Matrix4d& T, double noise = 0.0) {
    Rng rng(seed);
    const PointCloud scene = make_scene(seed + 1000, 2 * n + 10);
    Correspondences c;
    for (std::size_t i = 0; i < n; ++i) {
        const Eigen::Vector3d p = scene.points[i];
        Eigen::Vector3d q;
        if (i < n_in) {
            q = apply(T, p);
            if (noise > 0.0) q += Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal()) * noise;
        } else {
            q = apply(T, scene.points[n + rng.index(n)]);
        }
        c.src.push_back(p);
        c.tgt.push_back(q);
    }
    return c;
}

// The estimator tests' problem: a motion drawn from Rng(seed) (any angle, up to 2 m per axis) and
// `n_in` of its inliers, first, among `n` correspondences (make_correspondences, seed + 1).
struct RigidProblem {
    Eigen::Matrix4d T;
    Correspondences c;
};
inline RigidProblem rigid_problem(std::uint64_t seed, std::size_t n, std::size_t n_in,
                                  double noise = 0.0) {
    Rng rng(seed);
    const Eigen::Matrix4d T = random_rigid(rng, M_PI, 2.0);
    return {T, make_correspondences(seed + 1, n, n_in, T, noise)};
}

// How many of the first `n` entries a mask keeps (make_correspondences puts the inliers first).
inline std::size_t kept_among_first(const std::vector<std::uint8_t>& mask, std::size_t n) {
    std::size_t kept = 0;
    for (std::size_t i = 0; i < n && i < mask.size(); ++i) kept += mask[i] != 0;
    return kept;
}

// Labels of a make_correspondences set: its first `n_in` entries are the inliers.
inline std::vector<std::uint8_t> first_labelled(std::size_t n, std::size_t n_in) {
    std::vector<std::uint8_t> labels(n, 0);
    std::fill(labels.begin(), labels.begin() + std::ptrdiff_t(std::min(n, n_in)), 1);
    return labels;
}

// `run()` with one OpenMP thread, then with at least two: a seeded answer must not depend on the
// thread count. The caller's thread count is restored.
template <class Run>
auto with_one_then_many_threads(Run&& run) {
    const int saved = omp_get_max_threads();
    omp_set_num_threads(1);
    auto one = run();
    omp_set_num_threads(std::max(2, saved));
    auto many = run();
    omp_set_num_threads(saved);
    return std::make_pair(std::move(one), std::move(many));
}

// spec §6: RE = arccos((tr(R^T R_gt) - 1) / 2) in degrees, TE = ||t - t_gt|| in m.
inline double rotation_error_deg(const Eigen::Matrix4d& T, const Eigen::Matrix4d& T_gt) {
    const Eigen::Matrix3d R = T.topLeftCorner<3, 3>(), Rg = T_gt.topLeftCorner<3, 3>();
    const double c = std::clamp(((R.transpose() * Rg).trace() - 1.0) / 2.0, -1.0, 1.0);
    return std::acos(c) * 180.0 / M_PI;
}
inline double translation_error_m(const Eigen::Matrix4d& T, const Eigen::Matrix4d& T_gt) {
    return (T.topRightCorner<3, 1>() - T_gt.topRightCorner<3, 1>()).norm();
}

// RE < max_deg and TE < max_m, with both errors in the message when not.
inline ::testing::AssertionResult near_transform(const Eigen::Matrix4d& T,
                                                 const Eigen::Matrix4d& T_gt, double max_deg,
                                                 double max_m) {
    const double re = rotation_error_deg(T, T_gt), te = translation_error_m(T, T_gt);
    if (re < max_deg && te < max_m) return ::testing::AssertionSuccess();
    return ::testing::AssertionFailure() << "RE " << re << " deg (limit " << max_deg << "), TE "
                                         << te << " m (limit " << max_m << ")";
}

// Median over the points of `from` of the distance to the nearest point of `to`.
inline double median_nn_distance(const PointCloud& from, const PointCloud& to) {
    const geometry::KDTree3 tree(to.points);
    std::vector<double> dist;
    dist.reserve(from.size());
    for (const auto& p : from.points) {
        double d2 = 0.0;
        tree.nearest(p, &d2);
        dist.push_back(std::sqrt(d2));
    }
    std::nth_element(dist.begin(), dist.begin() + std::ptrdiff_t(dist.size() / 2), dist.end());
    return dist[dist.size() / 2];
}

// 16 whitespace-separated numbers, row-major (GTmat.txt, gt_T_0_6.txt).
inline Eigen::Matrix4d read_matrix4_txt(const std::string& path) {
    std::ifstream in(path);
    if (!in) throw std::runtime_error(path + ": cannot open");
    Eigen::Matrix4d T;
    for (int r = 0; r < 4; ++r) {
        for (int c = 0; c < 4; ++c) {
            if (!(in >> T(r, c))) throw std::runtime_error(path + ": expected 16 numbers");
        }
    }
    return T;
}

// Two correspondences: too few for any estimator (a rigid motion needs three).
inline Correspondences two_correspondences() {
    Correspondences two;
    two.src = {{0, 0, 0}, {1, 0, 0}};
    two.tgt = two.src;
    return two;
}

// A folder of real correspondences with their ground truth, as MAC ships them: corr_data.txt
// (xs ys zs xt yt zt per line) and GTmat.txt (T_tgt_src).
struct CorrespondenceSet {
    Correspondences c;
    Eigen::Matrix4d T_gt;
};
inline CorrespondenceSet read_correspondence_set(const std::filesystem::path& dir) {
    return {io::read_correspondences(dir / "corr_data.txt"),
            read_matrix4_txt((dir / "GTmat.txt").string())};
}

}  // namespace gmf::test
