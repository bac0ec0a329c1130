// SPDX-License-Identifier: MIT
// KITTI odometry files: velodyne scans (.bin), calib.txt and poses/XX.txt.
#pragma once

#include <Eigen/Core>
#include <array>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "gmf/core/point_cloud.hpp"

namespace gmf::io {

// A velodyne scan: little-endian float32 x, y, z, reflectance per point, no header.
struct KittiScan {
    PointCloud cloud;                // velodyne frame, metres
    std::vector<float> reflectance;  // one per point, [0, 1] in KITTI (not checked)
};

// The size must be a multiple of 16 bytes and every value finite (FormatError otherwise). An
// empty file is an empty scan.
KittiScan read_kitti_bin(const std::filesystem::path& path);
KittiScan parse_kitti_bin(std::string_view bytes, const std::string& name);
// Throws InvalidArgument when reflectance is neither empty (written as 0) nor one per point.
void write_kitti_bin(const std::filesystem::path& path, const KittiScan& scan);

// calib.txt: lines "P0: <12 numbers>" .. "P3:", "Tr: <12 numbers>" (3x4 row-major). The
// object-benchmark spelling "Tr_velo_to_cam:" is accepted for Tr; other keys ("D:", "R0_rect:",
// "Tr_imu_to_velo:") are ignored. At least one P or Tr must be present.
struct KittiCalib {
    std::array<Eigen::Matrix<double, 3, 4>, 4> P;  // camera i projection; zero when absent
    std::array<bool, 4> has_P{};                   // which of P0..P3 the file gave
    Eigen::Matrix4d Tr_velo_to_cam;                // cam0 <- velodyne; identity when absent
    bool has_Tr = false;
};
KittiCalib read_kitti_calib(const std::filesystem::path& path);
KittiCalib parse_kitti_calib(std::string_view text, const std::string& name);

// poses/XX.txt: one line of 12 numbers (3x4 row-major, cam0 of frame k -> cam0 of frame 0) per
// frame; returned as 4x4 with a (0 0 0 1) last row. Blank lines are skipped.
std::vector<Eigen::Matrix4d> read_kitti_poses(const std::filesystem::path& path);
std::vector<Eigen::Matrix4d> parse_kitti_poses(std::string_view text, const std::string& name);
void write_kitti_poses(const std::filesystem::path& path,
                       const std::vector<Eigen::Matrix4d>& poses);

}  // namespace gmf::io
