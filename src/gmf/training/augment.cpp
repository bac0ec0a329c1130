// SPDX-License-Identifier: MIT
#include "gmf/training/augment.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <string>
#include <utility>

#include "gmf/core/error.hpp"

namespace gmf::training {

namespace {
constexpr double kAugmentTwoPi = 6.283185307179586;
}  // namespace

void AugmentOptions::validate() const {
    const auto check = [](double v, const char* field, double hi) {
        if (!std::isfinite(v) || v < 0 || v > hi) {
            throw InvalidArgument(std::string("AugmentOptions.") + field + " = " +
                                  std::to_string(v) + ": must be in [0, " + std::to_string(hi) +
                                  "]");
        }
    };
    check(max_rotation, "max_rotation", kAugmentTwoPi);
    check(max_translation, "max_translation", 1e3);
    check(max_noise, "max_noise", 1.0);
}

Eigen::Matrix4d random_rigid_transform(Rng& rng, double max_rotation, double max_translation) {
    const double ax = rng.uniform() * max_rotation;
    const double ay = rng.uniform() * max_rotation;
    const double az = rng.uniform() * max_rotation;
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    T.topLeftCorner<3, 3>() = (Eigen::AngleAxisd(az, Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(ay, Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(ax, Eigen::Vector3d::UnitX()))
                                  .toRotationMatrix();
    for (int d = 0; d < 3; ++d) T(d, 3) = rng.uniform(-max_translation, max_translation);
    return T;
}

void augment_set(std::vector<Eigen::Vector3d>* src, std::vector<Eigen::Vector3d>* tgt,
                 Eigen::Matrix4d* T_tgt_src, const AugmentOptions& options, Rng& rng,
                 bool* swapped) {
    if (swapped) *swapped = false;
    if (!options.enabled) return;
    options.validate();
    if (options.swap && rng.uniform() < 0.5) {
        if (swapped) *swapped = true;
        std::swap(*src, *tgt);
        // Rigid inverse, exact up to round-off (no general 4×4 inversion).
        Eigen::Matrix4d inv = Eigen::Matrix4d::Identity();
        const Eigen::Matrix3d Rt = T_tgt_src->topLeftCorner<3, 3>().transpose();
        inv.topLeftCorner<3, 3>() = Rt;
        inv.topRightCorner<3, 1>() = -Rt * T_tgt_src->topRightCorner<3, 1>();
        *T_tgt_src = inv;
    }
    const Eigen::Matrix4d A =
        random_rigid_transform(rng, options.max_rotation, options.max_translation);
    const Eigen::Matrix3d R = A.topLeftCorner<3, 3>();
    const Eigen::Vector3d t = A.topRightCorner<3, 1>();
    for (auto& q : *tgt) q = R * q + t;
    *T_tgt_src = A * *T_tgt_src;
    if (options.max_noise > 0) {
        for (auto* cloud : {src, tgt}) {
            for (auto& p : *cloud) {
                for (int d = 0; d < 3; ++d) p[d] += rng.uniform(-options.max_noise, options.max_noise);
            }
        }
    }
}

}  // namespace gmf::training
