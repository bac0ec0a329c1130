// SPDX-License-Identifier: MIT
// Each correspondence's pixel in the two views (issue 4 items 5 and 6b): an end point projected
// through its view's camera (core/pair_views.hpp ViewCamera), as normalised image coordinates in
// torch's grid_sample convention with align_corners = false, so one number works for the
// 160×120 encoder input, its 20×15 feature map and the photo at any size:
//
//   u = fx·x/z + cx,  v = fy·y/z + cy      (pixel centres at integers, photo of W×H pixels)
//   gx = (2u + 1)/W − 1,  gy = (2v + 1)/H − 1   ∈ [−1, 1] inside the photo
//
// The rule for points the view did not see: a point with z ≤ kMinDepth (behind or at the camera)
// or whose pixel falls outside the photo (u ∉ [−½, W − ½) or v ∉ [−½, H − ½), the same test as
// evaluation/correspondence_render) gets the sentinel (kOutside, kOutside) and reads as colour /
// feature 0 and as "not visible" in the pixel encoding. Sampling inside the photo clamps at its
// border, so a visible point within half a pixel of the edge reads the edge pixel, not a blend
// with zero padding.
#pragma once

#include <torch/torch.h>

#include <Eigen/Core>
#include <vector>

#include "gmf/core/pair_views.hpp"

namespace gmf::models {

inline constexpr float kPixelOutside = -2.0f;  // both coordinates of an unseen end point
inline constexpr double kPixelMinDepth = 1e-6;  // m: z at or below this is not in front

// Normalised pixel of each point: [N, 2] float32 (gx, gy), kPixelOutside where unseen.
// InvalidArgument when K has a non-positive size or focal length.
torch::Tensor project_to_grid(const std::vector<Eigen::Vector3d>& points, const ViewCamera& camera);
// The same for a tensor of points [N, 3] (any floating dtype, any device; computed in float64 on
// the CPU) -> [N, 2] float32 on the points' device.
torch::Tensor project_to_grid(const torch::Tensor& points, const ViewCamera& camera);

// [..., 2] normalised pixels -> [...] bool: inside [−1, 1]² (the sentinel is outside).
torch::Tensor pixel_visible(const torch::Tensor& grid);

// Bilinear samples of `map` [B, C, H, W] at `grid` [B, N, 2] -> [B, C, N]: border-clamped inside
// the photo, exactly 0 where not visible. Differentiable in `map` (not in `grid`).
torch::Tensor sample_at_pixels(const torch::Tensor& map, const torch::Tensor& grid);

}  // namespace gmf::models
