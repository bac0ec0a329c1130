// SPDX-License-Identifier: MIT
// Rigid geometry on correspondence tensors, shared by the learned backbones (spec §4): pairwise
// distances, the spatial compatibility β, weighted Procrustes and applying a transform. Written
// with the reference's operation order so that float32 results match it (see docs/models.md).
#pragma once

#include <torch/torch.h>

namespace gmf::models {

// ‖x_i − x_j‖ for every pair: x [B, N, 3] -> [B, N, N]. Dense: O(N²) memory.
torch::Tensor pairwise_distance(const torch::Tensor& x);

// β_ij = clamp(1 − (d^P_ij − d^Q_ij)² / σ_d², min 0) from the two distance matrices [B, N, N]
// (spec §4). `sigma_d` is a one-element tensor (PointDSC's `sigma_spat` parameter) so that σ_d²
// is rounded in float32 exactly as in the reference.
torch::Tensor spatial_compatibility(const torch::Tensor& src_dist, const torch::Tensor& tgt_dist,
                                    const torch::Tensor& sigma_d);

// Weighted Kabsch, batched: the rigid T [S, 4, 4] minimising Σ_i w_i ‖R a_i + t − b_i‖² for
// a, b [S, n, 3] and w [S, n] (negative weights count as 0). Centroids divide by Σw + 1e-6 and
// R = V diag(1, 1, det(V Uᵀ)) Uᵀ from H = Aᵀ diag(w) B = U S Vᵀ, as the reference does, so a
// degenerate subset gives a finite (if meaningless) T rather than NaN.
torch::Tensor weighted_procrustes(const torch::Tensor& a, const torch::Tensor& b,
                                  const torch::Tensor& w);

// R p + t for p [B, N, 3] and T [B, 4, 4] -> [B, N, 3].
torch::Tensor transform_points(const torch::Tensor& T, const torch::Tensor& p);

}  // namespace gmf::models
