// SPDX-License-Identifier: MIT
#include "gmf/models/nn/geometry.hpp"

#include "gmf/core/error.hpp"

namespace gmf::models {

torch::Tensor pairwise_distance(const torch::Tensor& x) {
    // The difference form (not cdist's |a|²+|b|²−2ab expansion): it is exact near 0, which the
    // NMS radius test and β rely on. frobenius_norm is what Python's torch.norm(x, dim=-1) runs.
    return torch::frobenius_norm(x.unsqueeze(2) - x.unsqueeze(1), {-1});
}

torch::Tensor spatial_compatibility(const torch::Tensor& src_dist, const torch::Tensor& tgt_dist,
                                    const torch::Tensor& sigma_d) {
    const torch::Tensor diff = src_dist - tgt_dist;
    return torch::clamp_min(1.0 - diff.pow(2) / sigma_d.pow(2), 0.0);
}

torch::Tensor weighted_procrustes(const torch::Tensor& a, const torch::Tensor& b,
                                  const torch::Tensor& w) {
    require(a.dim() == 3 && a.size(2) == 3 && a.sizes() == b.sizes(),
            "weighted_procrustes: a and b must be [S, n, 3] of the same shape, got ", a.sizes(),
            " and ", b.sizes());
    require(w.dim() == 2 && w.size(0) == a.size(0) && w.size(1) == a.size(1),
            "weighted_procrustes: w must be [S, n], got ", w.sizes());
    const int64_t batch = a.size(0);
    const torch::Tensor weights = torch::clamp_min(w, 0.0);
    const torch::Tensor w3 = weights.unsqueeze(2);
    const torch::Tensor denom = weights.sum(1, /*keepdim=*/true).unsqueeze(2) + 1e-6;
    const torch::Tensor centroid_a = (a * w3).sum(1, /*keepdim=*/true) / denom;  // [S, 1, 3]
    const torch::Tensor centroid_b = (b * w3).sum(1, /*keepdim=*/true) / denom;
    const torch::Tensor am = a - centroid_a;
    const torch::Tensor bm = b - centroid_b;
    const torch::Tensor H = am.transpose(1, 2).matmul(torch::diag_embed(weights)).matmul(bm);

    // torch::svd returns V itself (not Vᵀ); R = V D Uᵀ with D fixing a reflection.
    auto [U, S, V] = torch::svd(H);
    const torch::Tensor Ut = U.transpose(1, 2);
    const torch::Tensor det = torch::det(V.matmul(Ut));
    torch::Tensor D = torch::eye(3, a.options()).unsqueeze(0).repeat({batch, 1, 1});
    D.select(1, 2).select(1, 2).copy_(det);
    const torch::Tensor R = V.matmul(D).matmul(Ut);
    const torch::Tensor t = centroid_b.transpose(1, 2) - R.matmul(centroid_a.transpose(1, 2));

    torch::Tensor T = torch::eye(4, a.options()).unsqueeze(0).repeat({batch, 1, 1});
    T.narrow(1, 0, 3).narrow(2, 0, 3).copy_(R);
    T.narrow(1, 0, 3).narrow(2, 3, 1).copy_(t);
    return T;
}

torch::Tensor transform_points(const torch::Tensor& T, const torch::Tensor& p) {
    const torch::Tensor R = T.narrow(1, 0, 3).narrow(2, 0, 3);
    const torch::Tensor t = T.narrow(1, 0, 3).narrow(2, 3, 1);
    return (R.matmul(p.transpose(1, 2)) + t).transpose(1, 2);
}

}  // namespace gmf::models
