// SPDX-License-Identifier: MIT
// The 3DMatch / 7-Scenes RGB-D frame layout: in one folder, frame-XXXXXX.color.{png,jpg},
// frame-XXXXXX.depth.png (16-bit, millimetres), frame-XXXXXX.pose.txt (4x4 camera-to-world) and
// camera-intrinsics.txt (3x3). Text files may use CRLF line ends and "9.07e-001" numbers.
//
// The text parsers live in rgbd.cpp and the frame loader in rgbd_frame.cpp, so that the fuzzers
// can link the parsers without the image libraries.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "gmf/core/image.hpp"

namespace gmf::io {

// A 3x3 K (3 lines of 3 numbers) with zero skew and a (0 0 1) last row; width/height are not in
// the file, so the caller gives them (InvalidArgument unless > 0).
PinholeIntrinsics read_intrinsics(const std::filesystem::path& path, int width = 640,
                                  int height = 480);
PinholeIntrinsics parse_intrinsics(std::string_view text, const std::string& name, int width = 640,
                                   int height = 480);
void write_intrinsics(const std::filesystem::path& path, const PinholeIntrinsics& K);

// A 4x4 matrix (4 lines of 4 numbers) whose last row is (0 0 0 1) and whose rotation block is
// orthonormal with det +1 within 1e-2 (FormatError naming the file otherwise: a scaled, sheared or
// mirrored matrix is not a pose). Not re-orthonormalised (see gmf::orthonormalized).
Eigen::Matrix4d read_pose(const std::filesystem::path& path);
Eigen::Matrix4d parse_pose(std::string_view text, const std::string& name);
void write_pose(const std::filesystem::path& path, const Eigen::Matrix4d& pose);

struct RgbdFrameOptions {
    double depth_scale = 1000.0;  // stored value per metre (3DMatch / 7-Scenes: millimetres)
    double max_depth = 0.0;       // [m] depths beyond this become 0 (invalid); 0 = no cut

    // Throws InvalidArgument naming the field unless depth_scale > 0 and max_depth >= 0 (finite).
    void validate() const;
};

struct RgbdFrame {
    int index = 0;
    ColorImage color;
    DepthImage depth;  // metres, 0 = invalid
    Eigen::Matrix4d pose_cam_to_world = Eigen::Matrix4d::Identity();
};

// The indices of the complete frames in `dir` (depth, colour png or jpg, and pose present),
// sorted. IoError when `dir` is not a readable directory.
std::vector<int> list_frames(const std::filesystem::path& dir);

// Reads frame `index` (colour: .color.png if present, else .color.jpg). FormatError naming both
// files and both sizes when the depth and colour images differ in size.
RgbdFrame read_rgbd_frame(const std::filesystem::path& dir, int index,
                          const RgbdFrameOptions& options = {});

// "frame-000042" for index 42 (the stem shared by a frame's files).
std::string frame_stem(int index);

}  // namespace gmf::io
