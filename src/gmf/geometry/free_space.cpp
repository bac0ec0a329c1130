// SPDX-License-Identifier: MIT
#include "gmf/geometry/free_space.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "gmf/core/error.hpp"
#include "gmf/geometry/camera.hpp"

namespace gmf::geometry {

void FreeSpaceOptions::validate() const {
    if (!std::isfinite(margin) || margin < 0) {
        throw InvalidArgument("FreeSpaceOptions.margin = " + std::to_string(margin) +
                              ": must be finite and >= 0");
    }
    if (window < 0 || window > 64) {
        throw InvalidArgument("FreeSpaceOptions.window = " + std::to_string(window) +
                              ": must be in [0, 64] pixels");
    }
}

namespace {

float free_space_min_valid(float a, float b) { return a <= 0 ? b : b <= 0 ? a : std::min(a, b); }

// One pass of the separable minimum over valid depths (0 = none, skipped): along x or along y.
DepthImage free_space_min_pass(const DepthImage& in, int window, bool along_x) {
    DepthImage out = in;
    const int n = along_x ? in.width : in.height;
    for (int y = 0; y < in.height; ++y) {
        for (int x = 0; x < in.width; ++x) {
            const int c = along_x ? x : y;
            float m = 0;
            for (int k = std::max(0, c - window); k <= std::min(n - 1, c + window); ++k) {
                m = free_space_min_valid(m, along_x ? in.at(k, y) : in.at(x, k));
            }
            out.at(x, y) = m;
        }
    }
    return out;
}

}  // namespace

DepthImage nearest_surface(const DepthImage& depth, int window) {
    if (window < 0) throw InvalidArgument("nearest_surface: window = " + std::to_string(window));
    if (depth.data.size() != std::size_t(depth.width) * std::size_t(depth.height)) {
        throw InvalidArgument("nearest_surface: a " + std::to_string(depth.width) + "x" +
                              std::to_string(depth.height) + " depth image with " +
                              std::to_string(depth.data.size()) + " values");
    }
    return free_space_min_pass(free_space_min_pass(depth, window, true), window, false);
}

FreeSpaceCheck free_space_check(const std::vector<Eigen::Vector3d>& points_cam,
                                const DepthImage& surface, const PinholeIntrinsics& K,
                                const FreeSpaceOptions& options) {
    options.validate();
    if (surface.width != K.width || surface.height != K.height ||
        surface.data.size() != std::size_t(surface.width) * std::size_t(surface.height)) {
        throw InvalidArgument("free_space_check: a " + std::to_string(surface.width) + "x" +
                              std::to_string(surface.height) + " depth view for intrinsics of " +
                              std::to_string(K.width) + "x" + std::to_string(K.height));
    }
    FreeSpaceCheck out;
    for (const Eigen::Vector3d& p : points_cam) {
        Eigen::Vector2d uv;
        if (!project(K, p, &uv)) continue;
        const int x = std::clamp(int(std::lround(uv.x())), 0, K.width - 1);
        const int y = std::clamp(int(std::lround(uv.y())), 0, K.height - 1);
        const float d = surface.at(x, y);
        if (!(d > 0)) continue;
        ++out.seen;
        out.violating += p.z() < double(d) - options.margin;
    }
    return out;
}

}  // namespace gmf::geometry
