// SPDX-License-Identifier: MIT
// One entry point for every point-cloud format, chosen by the file extension.
#pragma once

#include <filesystem>

#include "gmf/core/point_cloud.hpp"

namespace gmf::io {

// .ply, .pcd or .bin (KITTI velodyne; reflectance dropped), case-insensitive. Any other
// extension is a FormatError that lists the supported ones.
PointCloud read_point_cloud(const std::filesystem::path& path);

// .ply: binary little-endian float32; .pcd: binary; .bin: KITTI with reflectance 0.
void write_point_cloud(const std::filesystem::path& path, const PointCloud& cloud);

}  // namespace gmf::io
