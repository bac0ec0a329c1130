// SPDX-License-Identifier: MIT
// Images as plain row-major buffers: colour is 8-bit RGB (what the sensors and the PNG/JPEG files
// give), depth is metres as float with 0 = invalid (what every consumer wants after the scale).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace gmf {

struct ColorImage {
    int width = 0;
    int height = 0;
    std::vector<std::uint8_t> data;  // height * width * 3, row-major, RGB

    bool empty() const { return width == 0 || height == 0; }
    const std::uint8_t* at(int x, int y) const { return &data[(std::size_t(y) * width + x) * 3]; }
    std::uint8_t* at(int x, int y) { return &data[(std::size_t(y) * width + x) * 3]; }
};

struct DepthImage {
    int width = 0;
    int height = 0;
    std::vector<float> data;  // height * width, metres, 0 = invalid

    bool empty() const { return width == 0 || height == 0; }
    float at(int x, int y) const { return data[std::size_t(y) * width + x]; }
    float& at(int x, int y) { return data[std::size_t(y) * width + x]; }
};

// Pinhole intrinsics in pixels; (u, v) = (fx x/z + cx, fy y/z + cy) for camera coordinates x,y,z.
struct PinholeIntrinsics {
    int width = 640;
    int height = 480;
    double fx = 585.0;
    double fy = 585.0;
    double cx = 320.0;
    double cy = 240.0;

    Eigen::Matrix3d K() const {
        Eigen::Matrix3d k;
        k << fx, 0, cx, 0, fy, cy, 0, 0, 1;
        return k;
    }
};

}  // namespace gmf
