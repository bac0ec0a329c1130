// SPDX-License-Identifier: MIT
// Weighted rigid Procrustes (Kabsch): the T minimising sum_i w_i ||T p_i - q_i||^2. Used by RANSAC
// hypotheses, the "svd" baseline and the weighted-SVD heads of learned methods (spec §4, DGR:
// double-precision SVD).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

namespace gmf::geometry {

struct ProcrustesResult {
    Eigen::Matrix4d T_tgt_src = Eigen::Matrix4d::Identity();
    bool valid = false;
    std::string reason;  // why valid is false; empty otherwise
};

// Relative tolerance on the singular values of the centred, weighted point sets: below it the set
// counts as collinear (sigma_2 <= tol * sigma_1) and the rotation about that line is undetermined.
constexpr double kProcrustesDegenerateTol = 1e-6;

// Weights default to 1. Invalid input throws InvalidArgument: src/tgt/weights of different
// lengths, non-finite coordinates, negative or non-finite weights. Degenerate input returns
// valid = false with a reason: fewer than 3 points of positive weight, or a source or target set
// that is coincident or collinear. The rotation is always proper (det +1), also when the
// least-squares optimum would be a reflection.
ProcrustesResult weighted_procrustes(const std::vector<Eigen::Vector3d>& src,
                                     const std::vector<Eigen::Vector3d>& tgt,
                                     const std::vector<double>* weights = nullptr);

// Why a point set cannot fix a rotation ("<which> points coincide" / "<which> points are
// collinear", by the rule above, unit weights), or an empty string when it can. Estimators that
// fit on subsets (RANSAC, FGR) check their whole input with it: if the whole set is degenerate,
// every subset is, and no hypothesis would be more than arbitrary. Fewer than 3 points count as
// degenerate too.
std::string point_set_degeneracy(const std::vector<Eigen::Vector3d>& pts, const char* which);

namespace detail {
// The proper rotation R maximising tr(R H) for the cross-covariance H = sum w (p - p̄)(q - q̄)^T,
// and t = q̄ - R p̄. The inner step of weighted_procrustes, without checks, for hot loops (RANSAC).
Eigen::Matrix4d rigid_from_cross_covariance(const Eigen::Matrix3d& H,
                                            const Eigen::Vector3d& src_mean,
                                            const Eigen::Vector3d& tgt_mean);
}  // namespace detail

}  // namespace gmf::geometry
