// SPDX-License-Identifier: MIT
#include "gmf/models/pixel_projection.hpp"

#include <cmath>
#include <string>

#include "gmf/core/error.hpp"

namespace gmf::models {

namespace {

void require_projection_camera(const ViewCamera& c) {
    const PinholeIntrinsics& K = c.K;
    if (K.width <= 0 || K.height <= 0 || !(std::isfinite(K.fx) && K.fx > 0) ||
        !(std::isfinite(K.fy) && K.fy > 0) || !std::isfinite(K.cx) || !std::isfinite(K.cy) ||
        !c.T_cam_cloud.allFinite()) {
        throw InvalidArgument("project_to_grid: the camera needs width, height, fx, fy > 0 and "
                              "finite cx, cy, T_cam_cloud (got " + std::to_string(K.width) + "x" +
                              std::to_string(K.height) + ", fx " + std::to_string(K.fx) + ")");
    }
}

// One point -> (gx, gy), the sentinel when unseen.
void projection_grid_point(const ViewCamera& cam, const Eigen::Vector3d& p, float* out) {
    const Eigen::Vector3d c =
        cam.T_cam_cloud.topLeftCorner<3, 3>() * p + cam.T_cam_cloud.topRightCorner<3, 1>();
    out[0] = out[1] = kPixelOutside;
    if (!(c.z() > kPixelMinDepth)) return;
    const double u = cam.K.fx * c.x() / c.z() + cam.K.cx;
    const double v = cam.K.fy * c.y() / c.z() + cam.K.cy;
    if (!(u >= -0.5 && u < cam.K.width - 0.5 && v >= -0.5 && v < cam.K.height - 0.5)) return;
    out[0] = static_cast<float>((2.0 * u + 1.0) / cam.K.width - 1.0);
    out[1] = static_cast<float>((2.0 * v + 1.0) / cam.K.height - 1.0);
}

}  // namespace

torch::Tensor project_to_grid(const std::vector<Eigen::Vector3d>& points, const ViewCamera& camera) {
    require_projection_camera(camera);
    const auto n = static_cast<int64_t>(points.size());
    torch::Tensor grid = torch::empty({n, 2}, torch::kFloat32);
    float* g = grid.data_ptr<float>();
    for (int64_t i = 0; i < n; ++i) projection_grid_point(camera, points[static_cast<size_t>(i)], g + 2 * i);
    return grid;
}

torch::Tensor project_to_grid(const torch::Tensor& points, const ViewCamera& camera) {
    if (!points.defined() || points.dim() != 2 || points.size(1) != 3) {
        throw InvalidArgument("project_to_grid: points must be [N, 3]");
    }
    require_projection_camera(camera);
    const torch::Tensor p = points.detach().to(torch::kCPU, torch::kFloat64).contiguous();
    const int64_t n = p.size(0);
    torch::Tensor grid = torch::empty({n, 2}, torch::kFloat32);
    const double* a = p.data_ptr<double>();
    float* g = grid.data_ptr<float>();
    for (int64_t i = 0; i < n; ++i) {
        projection_grid_point(camera, Eigen::Vector3d(a[3 * i], a[3 * i + 1], a[3 * i + 2]),
                              g + 2 * i);
    }
    return grid.to(points.device());
}

torch::Tensor pixel_visible(const torch::Tensor& grid) {
    const torch::Tensor inside = (grid >= -1.0) & (grid <= 1.0);
    return inside.select(-1, 0) & inside.select(-1, 1);
}

torch::Tensor sample_at_pixels(const torch::Tensor& map, const torch::Tensor& grid) {
    if (!map.defined() || map.dim() != 4 || !grid.defined() || grid.dim() != 3 ||
        grid.size(2) != 2 || grid.size(0) != map.size(0)) {
        throw InvalidArgument("sample_at_pixels: need map [B, C, H, W] and grid [B, N, 2]");
    }
    namespace F = torch::nn::functional;
    const torch::Tensor g = grid.detach().to(map.dtype());
    // [B, C, 1, N]: the N points as one row of an output "image".
    const torch::Tensor s = F::grid_sample(map, g.unsqueeze(1),
                                           F::GridSampleFuncOptions()
                                               .mode(torch::kBilinear)
                                               .padding_mode(torch::kBorder)
                                               .align_corners(false))
                                .squeeze(2);
    return s * pixel_visible(g).unsqueeze(1).to(map.dtype());
}

}  // namespace gmf::models
