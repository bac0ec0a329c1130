// SPDX-License-Identifier: MIT
// PLY point clouds (Stanford polygon format), our own parser: ascii, binary_little_endian and
// binary_big_endian; any scalar type for any property.
//
// What is read: element "vertex" with x, y, z (required), red/green/blue (uchar -> c/255, ushort
// -> c/65535, float/double must lie in [0, 1]; "diffuse_red" etc. also count) and nx, ny, nz.
// Every other property and element (faces with list properties, too) is skipped. Rejected with a
// FormatError naming the file and the place: a missing "ply" or "end_header" line, unknown
// format, keyword or type, NaN/Inf coordinates or normals, truncated bodies, bytes after the last
// element, and element counts that the file is too small to hold (checked before allocating, so
// a hostile header cannot ask for gigabytes). A file with 0 vertices reads as an empty cloud.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

#include "gmf/core/point_cloud.hpp"

namespace gmf::io {

enum class PlyFormat { kAscii, kBinaryLittleEndian, kBinaryBigEndian };

// Reads a file (IoError when missing) and parses it.
PointCloud read_ply(const std::filesystem::path& path);

// Parses PLY bytes; `name` is used in error messages (a path, usually).
PointCloud parse_ply(std::string_view bytes, const std::string& name);

// The bytes write_ply would write (what the round-trip tests and fuzz seeds use).
std::string format_ply(const PointCloud& cloud, PlyFormat format = PlyFormat::kBinaryLittleEndian,
                       bool as_double = false, const std::string& name = "ply");

// Writes atomically: float32 (or float64 with as_double) x y z, float32 nx ny nz when the cloud
// has normals, uchar red green blue when it has colours. Throws InvalidArgument for clouds with
// non-finite values or colours outside [0, 1], IoError when the file cannot be written.
void write_ply(const std::filesystem::path& path, const PointCloud& cloud,
               PlyFormat format = PlyFormat::kBinaryLittleEndian, bool as_double = false);

}  // namespace gmf::io
