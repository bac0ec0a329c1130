// SPDX-License-Identifier: MIT
// PCD v0.7 point clouds (the Point Cloud Library's format), our own parser: DATA ascii and binary.
// DATA binary_compressed is rejected with a FormatError saying it is not supported.
//
// Fields used: x y z (required, COUNT 1), rgb or rgba (4 bytes, any TYPE: the packed 0x??RRGGBB
// bits, alpha ignored), normal_x normal_y normal_z; every other field (and "_" padding) is
// skipped using its SIZE, TYPE and COUNT. WIDTH * HEIGHT must equal POINTS; the binary body must
// hold exactly POINTS rows. A cloud of 0 points reads as an empty cloud.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

#include "gmf/core/point_cloud.hpp"

namespace gmf::io {

struct PcdOptions {
    // Organised clouds (HEIGHT > 1) mark pixels without a return by NaN x, y, z. false: any NaN is
    // a FormatError naming the point. true: points with a NaN coordinate or normal are dropped.
    // Inf is always an error: no writer uses it to mean "missing".
    bool drop_nan = false;
};

PointCloud read_pcd(const std::filesystem::path& path, const PcdOptions& options = {});
PointCloud parse_pcd(std::string_view bytes, const std::string& name,
                     const PcdOptions& options = {});

// The bytes write_pcd would write.
std::string format_pcd(const PointCloud& cloud, bool binary = true,
                       const std::string& name = "pcd");

// Writes atomically: float32 x y z, float32 normal_x.. when present, rgb as TYPE U SIZE 4 packed
// 0x00RRGGBB when coloured; HEIGHT 1. Throws InvalidArgument for non-finite values, IoError.
void write_pcd(const std::filesystem::path& path, const PointCloud& cloud, bool binary = true);

}  // namespace gmf::io
