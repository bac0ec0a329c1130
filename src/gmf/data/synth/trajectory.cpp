// SPDX-License-Identifier: MIT
#include "gmf/data/synth/trajectory.hpp"

#include <cmath>

namespace gmf::data::synth {

CameraPath::CameraPath(const Scene& scene, Rng& rng, const CameraPathOptions& options)
    : centre_(scene.centre),
      radius_(scene.camera_radius),
      height_(rng.uniform(options.height_min, options.height_max)),
      pitch_(-rng.uniform(10.0, 25.0) * M_PI / 180.0),
      direction_(rng.uniform() < 0.5 ? 1.0 : -1.0) {
    for (double& p : phase_) p = rng.uniform(0.0, 2.0 * M_PI);
}

Eigen::Matrix4d CameraPath::pose(double s) const {
    const double a = direction_ * s;
    const double r = radius_ * (0.55 + 0.45 * std::sin(0.5 * s + phase_[0]));
    const Eigen::Vector3d position(centre_.x() + r * std::cos(a), centre_.y() + r * std::sin(a),
                                   height_ + 0.15 * std::sin(1.3 * s + phase_[1]));
    // Heading: outwards, swinging up to ~20 degrees either side, as a person scanning would.
    const double yaw = a + 0.35 * std::sin(0.7 * s + phase_[2]);
    const double pitch = pitch_ + 0.12 * std::sin(0.9 * s + phase_[3]);
    const double roll = 0.04 * std::sin(1.1 * s + phase_[4]);
    const Eigen::Vector3d forward(std::cos(yaw) * std::cos(pitch), std::sin(yaw) * std::cos(pitch),
                                  std::sin(pitch));
    const Eigen::Vector3d right0 = forward.cross(Eigen::Vector3d::UnitZ()).normalized();
    const Eigen::Vector3d down0 = forward.cross(right0);
    const Eigen::Vector3d right = std::cos(roll) * right0 + std::sin(roll) * down0;
    const Eigen::Vector3d down = forward.cross(right);
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    T.block<3, 1>(0, 0) = right;
    T.block<3, 1>(0, 1) = down;
    T.block<3, 1>(0, 2) = forward;
    T.block<3, 1>(0, 3) = position;
    return T;
}

}  // namespace gmf::data::synth
