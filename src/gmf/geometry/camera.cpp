// SPDX-License-Identifier: MIT
#include "gmf/geometry/camera.hpp"

#include <cmath>
#include <string>

#include "gmf/core/error.hpp"

namespace gmf::geometry {

namespace {

std::string size_text(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

}  // namespace

PointCloud back_project(const DepthImage& depth, const PinholeIntrinsics& K,
                        const ColorImage* color, int stride, double max_depth) {
    if (stride < 1) {
        throw InvalidArgument("back_project: stride = " + std::to_string(stride) +
                              ": must be >= 1");
    }
    if (!(max_depth >= 0.0)) {
        throw InvalidArgument("back_project: max_depth = " + std::to_string(max_depth) +
                              ": must be >= 0 (0 = no cut)");
    }
    if (!(K.fx > 0.0 && K.fy > 0.0 && std::isfinite(K.fx) && std::isfinite(K.fy) &&
          std::isfinite(K.cx) && std::isfinite(K.cy))) {
        throw InvalidArgument("back_project: intrinsics need finite fx, fy > 0, cx, cy");
    }
    if (depth.data.size() != std::size_t(depth.width) * std::size_t(depth.height)) {
        throw InvalidArgument("back_project: depth image " + size_text(depth.width, depth.height) +
                              " holds " + std::to_string(depth.data.size()) + " values");
    }
    if (K.width != depth.width || K.height != depth.height) {
        throw InvalidArgument("back_project: intrinsics are for " + size_text(K.width, K.height) +
                              " but the depth image is " + size_text(depth.width, depth.height));
    }
    if (color && (color->width != depth.width || color->height != depth.height ||
                  color->data.size() != depth.data.size() * 3)) {
        throw InvalidArgument("back_project: colour image " +
                              size_text(color->width, color->height) +
                              " differs from depth image " + size_text(depth.width, depth.height));
    }
    PointCloud cloud;
    const double inv_fx = 1.0 / K.fx;
    const double inv_fy = 1.0 / K.fy;
    for (int y = 0; y < depth.height; y += stride) {
        for (int x = 0; x < depth.width; x += stride) {
            const double d = depth.at(x, y);
            // !(d > 0) also drops NaN.
            if (!(d > 0.0) || !std::isfinite(d) || (max_depth > 0.0 && d > max_depth)) continue;
            cloud.points.emplace_back((x - K.cx) * d * inv_fx, (y - K.cy) * d * inv_fy, d);
            if (color) {
                const std::uint8_t* c = color->at(x, y);
                cloud.colors.emplace_back(c[0] / 255.0, c[1] / 255.0, c[2] / 255.0);
            }
        }
    }
    return cloud;
}

bool project(const PinholeIntrinsics& K, const Eigen::Vector3d& p_cam, Eigen::Vector2d* uv) {
    if (!(p_cam.z() > 0.0)) return false;
    const double u = K.fx * p_cam.x() / p_cam.z() + K.cx;
    const double v = K.fy * p_cam.y() / p_cam.z() + K.cy;
    if (!(u >= -0.5 && u < K.width - 0.5 && v >= -0.5 && v < K.height - 0.5)) return false;
    *uv = Eigen::Vector2d(u, v);
    return true;
}

}  // namespace gmf::geometry
