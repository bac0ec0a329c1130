// SPDX-License-Identifier: MIT
#include "gmf/geometry/normals.hpp"

#include <open3d/geometry/KDTreeSearchParam.h>
#include <open3d/geometry/PointCloud.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "gmf/core/error.hpp"
#include "gmf/geometry/kdtree.hpp"

namespace gmf::geometry {
namespace {

void check_input(const PointCloud& cloud, const NormalOptions& options, const char* what) {
    options.validate();
    try {
        validate_point_cloud(cloud, std::string(what) + ": input cloud");
    } catch (const FormatError& e) {
        throw InvalidArgument(e.what());
    }
}

// The unit normal of a neighbourhood, or (0, 0, 1) when it spans no plane.
Eigen::Vector3d pca_normal(const std::vector<Eigen::Vector3d>& pts,
                           const std::vector<std::uint32_t>& idx) {
    const Eigen::Vector3d fallback(0.0, 0.0, 1.0);
    if (idx.size() < 3) return fallback;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (std::uint32_t j : idx) mean += pts[j];
    mean /= double(idx.size());
    // Centred second moments: the cumulant form (E[pp^T] - mean mean^T) loses digits for clouds
    // far from the origin.
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (std::uint32_t j : idx) {
        const Eigen::Vector3d d = pts[j] - mean;
        cov.noalias() += d * d.transpose();
    }
    if (cov.cwiseAbs().maxCoeff() == 0.0) return fallback;
    // The closed-form 3x3 solver: ~10x faster than the iterative one and, on the noisy planes of
    // real scans, as accurate (the smallest eigenvalue is well separated).
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig;
    eig.computeDirect(cov, Eigen::ComputeEigenvectors);
    const Eigen::Vector3d n = eig.eigenvectors().col(0);
    const double len = n.norm();
    return len > 0.0 && std::isfinite(len) ? Eigen::Vector3d(n / len) : fallback;
}

void orient(PointCloud& cloud, const NormalOptions& options) {
    for (std::size_t i = 0; i < cloud.size(); ++i) {
        if (cloud.normals[i].dot(options.orient_towards - cloud.points[i]) < 0.0) {
            cloud.normals[i] = -cloud.normals[i];
        }
    }
}

}  // namespace

void NormalOptions::validate() const {
    if (!(radius > 0.0) || !std::isfinite(radius)) {
        throw InvalidArgument("NormalOptions.radius = " + std::to_string(radius) +
                              ": must be finite and > 0");
    }
    if (max_nn < 3) {
        throw InvalidArgument("NormalOptions.max_nn = " + std::to_string(max_nn) +
                              ": must be >= 3 (a plane needs 3 points)");
    }
    if (!orient_towards.allFinite()) {
        throw InvalidArgument("NormalOptions.orient_towards: must be finite");
    }
}

void estimate_normals(PointCloud& cloud, const NormalOptions& options) {
    check_input(cloud, options, "estimate_normals");
    const std::size_t n = cloud.size();
    cloud.normals.assign(n, Eigen::Vector3d::Zero());
    if (n == 0) return;
    const KDTree3 tree(cloud.points);
    const auto ni = std::int64_t(n);
#pragma omp parallel
    {
        std::vector<std::uint32_t> idx;
        std::vector<double> d2;
#pragma omp for schedule(dynamic, 256)
        for (std::int64_t i = 0; i < ni; ++i) {
            const auto k = std::size_t(i);
            tree.hybrid(cloud.points[k], options.radius, options.max_nn, &idx, &d2);
            cloud.normals[k] = pca_normal(cloud.points, idx);
        }
    }
    if (options.orient) orient(cloud, options);
}

namespace detail {

void estimate_normals_open3d(PointCloud& cloud, const NormalOptions& options) {
    check_input(cloud, options, "estimate_normals_open3d");
    if (cloud.empty()) {
        cloud.normals.clear();
        return;
    }
    open3d::geometry::PointCloud o3d;
    o3d.points_ = cloud.points;
    // Open3D would orient new normals like existing ones; starting without any keeps the result a
    // function of the points alone.
    o3d.EstimateNormals(open3d::geometry::KDTreeSearchParamHybrid(options.radius, options.max_nn));
    if (options.orient) o3d.OrientNormalsTowardsCameraLocation(options.orient_towards);
    cloud.normals = std::move(o3d.normals_);
    for (auto& nrm : cloud.normals) {
        const double len = nrm.norm();
        // Open3D's fast eigen-solver is unit length only to its own round-off.
        nrm = len > 0.0 ? Eigen::Vector3d(nrm / len) : Eigen::Vector3d(0.0, 0.0, 1.0);
    }
}

}  // namespace detail
}  // namespace gmf::geometry
