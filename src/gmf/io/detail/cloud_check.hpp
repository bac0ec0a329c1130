// SPDX-License-Identifier: MIT
// What every point-cloud writer checks first, so that it never writes a file its own reader (or
// anyone's) would reject: finite points and normals, colours in [0, 1], matching lengths.
#pragma once

#include <string>

#include "gmf/core/point_cloud.hpp"

namespace gmf::io::detail {

// Throws InvalidArgument "<name>: cannot write: <problem>". With `float32`, coordinates must also
// fit a float (|v| <= FLT_MAX).
void check_cloud_for_writing(const PointCloud& cloud, const std::string& name, bool float32);

// Colour channel in [0, 1] -> 0..255, rounded.
unsigned char color_to_u8(double c);

}  // namespace gmf::io::detail
