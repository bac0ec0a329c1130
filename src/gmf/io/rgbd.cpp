// SPDX-License-Identifier: MIT
// The text files of the RGB-D layout (intrinsics, poses); image code stays in rgbd_frame.cpp.
#include "gmf/io/rgbd.hpp"

#include <Eigen/LU>  // determinant
#include <cmath>
#include <cstdio>

#include "gmf/core/error.hpp"
#include "gmf/io/mapped_file.hpp"
#include "gmf/io/atomic_file.hpp"
#include "gmf/io/detail/text.hpp"

namespace gmf::io {

namespace {

// Reads exactly `rows` lines of `cols` numbers; any further non-blank line is an error.
template <int Rows, int Cols>
Eigen::Matrix<double, Rows, Cols> parse_matrix(std::string_view text, const std::string& name,
                                               const char* what) {
    Eigen::Matrix<double, Rows, Cols> m;
    detail::LineCursor cur(text);
    std::string_view line;
    for (int r = 0; r < Rows; ++r) {
        if (!cur.next_nonblank(&line)) {
            detail::fail(name, cur.line_number(),
                         std::string("file ends after ") + std::to_string(r) + " of " +
                             std::to_string(Rows) + " rows of the " + what);
        }
        double v[Cols];
        detail::parse_numbers(line, name, cur.line_number(), v, Cols,
                              "row " + std::to_string(r + 1) + " of the " + what);
        for (int c = 0; c < Cols; ++c) m(r, c) = v[c];
    }
    if (cur.next_nonblank(&line)) {
        detail::fail(name, cur.line_number(),
                     std::string("unexpected text after the ") + what + ": " + detail::quote(line));
    }
    return m;
}

template <typename Matrix>
std::string format_rows(const Matrix& m) {
    std::string out;
    for (int r = 0; r < m.rows(); ++r) {
        for (int c = 0; c < m.cols(); ++c) {
            out += detail::format_double(m(r, c));
            out += c + 1 == m.cols() ? '\n' : ' ';
        }
    }
    return out;
}

}  // namespace

PinholeIntrinsics parse_intrinsics(std::string_view text, const std::string& name, int width,
                                   int height) {
    if (width <= 0 || height <= 0) {
        throw InvalidArgument(name + ": image size " + std::to_string(width) + "x" +
                              std::to_string(height) + " must be positive");
    }
    const Eigen::Matrix3d k = parse_matrix<3, 3>(text, name, "3x3 intrinsic matrix");
    constexpr double kTol = 1e-9;
    if (std::abs(k(0, 1)) > kTol) detail::fail(name, 1, "non-zero skew K(0,1) is not supported");
    if (std::abs(k(1, 0)) > kTol || std::abs(k(2, 0)) > kTol || std::abs(k(2, 1)) > kTol ||
        std::abs(k(2, 2) - 1.0) > kTol) {
        detail::fail(name, 0, "not a pinhole K: expected zeros below the diagonal and K(2,2) = 1");
    }
    if (!(k(0, 0) > 0.0) || !(k(1, 1) > 0.0)) {
        detail::fail(name, 0,
                     "focal lengths must be positive (fx " + detail::format_double(k(0, 0)) +
                         ", fy " + detail::format_double(k(1, 1)) + ")");
    }
    PinholeIntrinsics K;
    K.width = width;
    K.height = height;
    K.fx = k(0, 0);
    K.fy = k(1, 1);
    K.cx = k(0, 2);
    K.cy = k(1, 2);
    return K;
}

PinholeIntrinsics read_intrinsics(const std::filesystem::path& path, int width, int height) {
    return parse_intrinsics(MappedFile(path).bytes(), path.string(), width, height);
}

void write_intrinsics(const std::filesystem::path& path, const PinholeIntrinsics& K) {
    if (!(K.fx > 0.0 && K.fy > 0.0 && std::isfinite(K.fx) && std::isfinite(K.fy) &&
          std::isfinite(K.cx) && std::isfinite(K.cy))) {
        throw InvalidArgument(path.string() +
                              ": cannot write: intrinsics need finite fx, fy > 0, cx, cy");
    }
    write_file_atomic(path, format_rows(K.K()));
}

// Real 7-Scenes poses are printed with 7-8 digits and drift from orthonormal by up to 2e-4; a
// scaled, sheared or mirrored matrix is off by far more than this.
constexpr double kRigidTol = 1e-2;

Eigen::Matrix4d parse_pose(std::string_view text, const std::string& name) {
    const Eigen::Matrix4d T = parse_matrix<4, 4>(text, name, "4x4 pose");
    constexpr double kTol = 1e-6;
    if ((T.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > kTol) {
        detail::fail(name, 0, "the last row of the pose must be 0 0 0 1");
    }
    const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
    const double ortho = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
    const double det = R.determinant();
    if (ortho > kRigidTol || std::abs(det - 1.0) > kRigidTol) {
        detail::fail(name, 0,
                     "not a rigid pose: the rotation block has max |R^T R - I| = " +
                         detail::format_double(ortho) + " and det " + detail::format_double(det) +
                         " (expected an orthonormal R with det +1)");
    }
    // Poses are in metres: beyond 10,000 km the translation is a unit or format error, and its
    // square (in RE/TE and every residual) would overflow to Inf and print as null.
    constexpr double kMaxTranslation = 1e7;
    const double t = T.topRightCorner<3, 1>().cwiseAbs().maxCoeff();
    if (!(t <= kMaxTranslation)) {
        detail::fail(name, 0,
                     "translation component " + detail::format_double(t) +
                         " m is beyond 1e7 m (10,000 km); poses are rigid transforms in metres");
    }
    return T;
}

Eigen::Matrix4d read_pose(const std::filesystem::path& path) {
    return parse_pose(MappedFile(path).bytes(), path.string());
}

void write_pose(const std::filesystem::path& path, const Eigen::Matrix4d& pose) {
    if (!pose.allFinite()) throw InvalidArgument(path.string() + ": cannot write: pose not finite");
    write_file_atomic(path, format_rows(pose));
}

void RgbdFrameOptions::validate() const {
    if (!(depth_scale > 0.0 && std::isfinite(depth_scale))) {
        throw InvalidArgument("RgbdFrameOptions.depth_scale = " +
                              detail::format_double(depth_scale) + ": must be finite and > 0");
    }
    if (!(max_depth >= 0.0 && std::isfinite(max_depth))) {
        throw InvalidArgument("RgbdFrameOptions.max_depth = " + detail::format_double(max_depth) +
                              ": must be finite and >= 0 (0 = no cut)");
    }
}

std::string frame_stem(int index) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "frame-%06d", index);
    return buf;
}

}  // namespace gmf::io
