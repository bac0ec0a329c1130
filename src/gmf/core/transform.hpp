// SPDX-License-Identifier: MIT
// Rigid transforms as 4x4 double matrices. Names carry frames: T_tgt_src maps source points into the
// target frame, q = R p + t (spec §1).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace gmf {

inline Eigen::Matrix4d make_transform(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    T.topLeftCorner<3, 3>() = R;
    T.topRightCorner<3, 1>() = t;
    return T;
}

// Inverse of a rigid transform (exact, no general matrix inverse).
inline Eigen::Matrix4d inverse_rigid(const Eigen::Matrix4d& T) {
    const Eigen::Matrix3d Rt = T.topLeftCorner<3, 3>().transpose();
    return make_transform(Rt, -Rt * T.topRightCorner<3, 1>());
}

inline Eigen::Vector3d apply(const Eigen::Matrix4d& T, const Eigen::Vector3d& p) {
    return T.topLeftCorner<3, 3>() * p + T.topRightCorner<3, 1>();
}

// True when the upper 3x3 is a rotation (orthonormal, det +1) within `tol` and the last row is
// (0 0 0 1).
bool is_rigid(const Eigen::Matrix4d& T, double tol = 1e-4);

// The nearest rotation to the upper 3x3 (SVD projection), e.g. for matrices read from text files
// with 6 printed digits.
Eigen::Matrix4d orthonormalized(const Eigen::Matrix4d& T);

}  // namespace gmf
