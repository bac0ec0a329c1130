// SPDX-License-Identifier: MIT
#include "gmf/core/transform.hpp"

#include <Eigen/SVD>

namespace gmf {

bool is_rigid(const Eigen::Matrix4d& T, double tol) {
    if (!T.allFinite()) return false;
    const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
    if ((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > tol) return false;
    if (std::abs(R.determinant() - 1.0) > tol) return false;
    return (T.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() <= tol;
}

Eigen::Matrix4d orthonormalized(const Eigen::Matrix4d& T) {
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(T.topLeftCorner<3, 3>(),
                                          Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
    D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
    return make_transform(svd.matrixU() * D * svd.matrixV().transpose(), T.topRightCorner<3, 1>());
}

}  // namespace gmf
