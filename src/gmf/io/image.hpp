// SPDX-License-Identifier: MIT
// Colour and depth images through libpng and libjpeg (linked privately into gmf_core). Files are
// decoded from memory, so a truncated or corrupt file is a FormatError naming it, never a crash or
// a half-grey image; libjpeg's "premature end of data" warnings count as errors too.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

#include "gmf/core/image.hpp"

namespace gmf::io {

// PNG (8-bit RGB, RGBA, grey, grey+alpha, palette; 16-bit channels are shifted >> 8; alpha is
// dropped) or baseline/progressive JPEG (RGB or grey), told apart by their magic bytes, not the
// file name.
ColorImage read_color_image(const std::filesystem::path& path);
ColorImage decode_color_image(std::string_view bytes, const std::string& name);

// A camera's colour view (what GMF fuses): read_color_image, except that a 16-bit
// single-channel PNG, a depth map (3DMatch's *.depth.png, gmf synth's) that read_color_image
// would turn into a grey picture of the depth, is an InvalidArgument naming the file. Used by
// `gmf register --src-image/--tgt-image` and gmf.register's image paths.
ColorImage read_color_view(const std::filesystem::path& path);

// Atomic 8-bit RGB PNG. InvalidArgument when the buffer size differs from width * height * 3.
void write_png(const std::filesystem::path& path, const ColorImage& image);
std::string encode_png(const ColorImage& image, const std::string& name = "png");

// A 16-bit greyscale PNG: depth [m] = value / depth_scale, 0 = invalid. An 8-bit or colour PNG
// is a FormatError (a depth map saved as 8 bits has lost its range). InvalidArgument unless
// depth_scale is finite and > 0.
DepthImage read_depth_png(const std::filesystem::path& path, double depth_scale = 1000.0);
DepthImage decode_depth_png(std::string_view bytes, const std::string& name,
                            double depth_scale = 1000.0);

// Atomic 16-bit greyscale PNG of round(depth * depth_scale). InvalidArgument for negative or
// non-finite depths and for depths whose value exceeds 65535 (65.535 m at scale 1000).
void write_depth_png(const std::filesystem::path& path, const DepthImage& depth,
                     double depth_scale = 1000.0);
std::string encode_depth_png(const DepthImage& depth, double depth_scale = 1000.0,
                             const std::string& name = "png");

}  // namespace gmf::io
