// SPDX-License-Identifier: MIT
#include "gmf/geometry/procrustes.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <string>

#include "gmf/core/error.hpp"
#include "gmf/core/transform.hpp"

namespace gmf::geometry {
namespace {

// Why the centred set cannot fix a rotation, or empty when it can. `scatter` is the weighted
// second moment about the mean (weights summing to 1), so its eigenvalues are squared RMS spreads.
std::string degeneracy(const Eigen::Matrix3d& scatter, const Eigen::Vector3d& mean,
                       const char* which) {
    const Eigen::Vector3d ev = scatter.selfadjointView<Eigen::Lower>().eigenvalues();  // ascending
    const double s1 = std::sqrt(std::max(ev(2), 0.0));
    const double s2 = std::sqrt(std::max(ev(1), 0.0));
    // A spread at round-off level of the coordinates themselves is no spread at all.
    if (s1 <= 1e-12 * std::max(1.0, mean.norm())) {
        return std::string(which) + " points coincide";
    }
    if (s2 <= kProcrustesDegenerateTol * s1) {
        return std::string(which) + " points are collinear";
    }
    return {};
}

}  // namespace

std::string point_set_degeneracy(const std::vector<Eigen::Vector3d>& pts, const char* which) {
    const std::size_t n = pts.size();
    if (n < 3) {
        return std::to_string(n) + " " + which + " points; need at least 3";
    }
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const auto& p : pts) mean += p;
    mean /= double(n);
    Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
    for (const auto& p : pts) {
        const Eigen::Vector3d d = p - mean;
        scatter.noalias() += d * d.transpose();
    }
    scatter /= double(n);
    return degeneracy(scatter, mean, which);
}

namespace detail {

Eigen::Matrix4d rigid_from_cross_covariance(const Eigen::Matrix3d& H,
                                            const Eigen::Vector3d& src_mean,
                                            const Eigen::Vector3d& tgt_mean) {
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
    const Eigen::Matrix3d& U = svd.matrixU();
    const Eigen::Matrix3d& V = svd.matrixV();
    // Flipping the axis of the smallest singular value turns a reflection into the best proper
    // rotation (Umeyama 1991).
    Eigen::Vector3d d(1.0, 1.0, (V * U.transpose()).determinant() < 0.0 ? -1.0 : 1.0);
    const Eigen::Matrix3d R = V * d.asDiagonal() * U.transpose();
    return make_transform(R, tgt_mean - R * src_mean);
}

}  // namespace detail

ProcrustesResult weighted_procrustes(const std::vector<Eigen::Vector3d>& src,
                                     const std::vector<Eigen::Vector3d>& tgt,
                                     const std::vector<double>* weights) {
    const std::size_t n = src.size();
    if (tgt.size() != n) {
        throw InvalidArgument("weighted_procrustes: " + std::to_string(n) + " source points but " +
                              std::to_string(tgt.size()) + " target points");
    }
    if (weights && weights->size() != n) {
        throw InvalidArgument("weighted_procrustes: " + std::to_string(weights->size()) +
                              " weights for " + std::to_string(n) + " points");
    }
    std::size_t positive = 0;
    double wsum = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
        if (!src[i].allFinite() || !tgt[i].allFinite()) {
            throw InvalidArgument("weighted_procrustes: point pair " + std::to_string(i) +
                                  " has a non-finite coordinate");
        }
        const double w = weights ? (*weights)[i] : 1.0;
        if (!(w >= 0.0) || !std::isfinite(w)) {
            throw InvalidArgument("weighted_procrustes: weight " + std::to_string(i) + " = " +
                                  std::to_string(w) + ": must be finite and >= 0");
        }
        if (w > 0.0) {
            ++positive;
            wsum += w;
        }
    }
    ProcrustesResult result;
    if (positive < 3) {
        result.reason = "weighted_procrustes: " + std::to_string(positive) +
                        " points with positive weight; need at least 3";
        return result;
    }

    Eigen::Vector3d ps = Eigen::Vector3d::Zero(), pt = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < n; ++i) {
        const double w = weights ? (*weights)[i] : 1.0;
        ps += w * src[i];
        pt += w * tgt[i];
    }
    ps /= wsum;
    pt /= wsum;
    Eigen::Matrix3d H = Eigen::Matrix3d::Zero(), Ss = Eigen::Matrix3d::Zero(),
                    St = Eigen::Matrix3d::Zero();
    for (std::size_t i = 0; i < n; ++i) {
        const double w = (weights ? (*weights)[i] : 1.0) / wsum;
        if (w == 0.0) continue;
        const Eigen::Vector3d a = src[i] - ps, b = tgt[i] - pt;
        H.noalias() += w * a * b.transpose();
        Ss.noalias() += w * a * a.transpose();
        St.noalias() += w * b * b.transpose();
    }
    std::string why = degeneracy(Ss, ps, "source");
    if (why.empty()) why = degeneracy(St, pt, "target");
    if (!why.empty()) {
        result.reason = "weighted_procrustes: " + why + " (the rotation is undetermined)";
        return result;
    }
    result.T_tgt_src = detail::rigid_from_cross_covariance(H, ps, pt);
    result.valid = true;
    return result;
}

}  // namespace gmf::geometry
