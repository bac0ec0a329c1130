// SPDX-License-Identifier: MIT
// PointDSC's transform for the transformation loss (spec §5), as the reference trains: the
// hypotheses of the top-scored seeds, differentiable through local spectral matching and the
// weighted SVD; the choice among them is not.
#include <algorithm>
#include <vector>

#include "gmf/models/backbones/pointdsc.hpp"
#include "gmf/models/backbones/pointdsc_solver.hpp"
#include "gmf/models/nn/geometry.hpp"

namespace gmf::models {

torch::Tensor PointDSCImpl::training_transform(const BackboneInput& input,
                                               const BackboneOutput& out) {
    const SeedSolverOptions& so = options.solver();
    const torch::Tensor normed = torch::nn::functional::normalize(
        out.features.permute({0, 2, 1}),
        torch::nn::functional::NormalizeFuncOptions().p(2).dim(-1));  // [B, N, C]
    const int64_t n = input.num_corr();
    const int64_t k = std::min<int64_t>(so.k, n - 1);
    const int64_t num_seeds =
        std::max<int64_t>(1, static_cast<int64_t>(static_cast<double>(n) * so.seed_ratio));
    std::vector<torch::Tensor> per_set;
    for (int64_t b = 0; b < input.batch_size(); ++b) {
        if (k < 3) {  // too small for a neighbourhood: the plain weighted SVD
            per_set.push_back(weighted_svd_transform(input, out.logits)[b]);
            continue;
        }
        const torch::Tensor src = input.src[b], tgt = input.tgt[b];
        torch::Tensor seeds, idx;
        {
            torch::NoGradGuard no_grad;  // which rows take part is not differentiable
            seeds = std::get<1>(out.logits[b].detach().topk(num_seeds));
            idx = feature_knn(normed[b].detach(), seeds, k);  // [S, k]
        }
        const torch::Tensor M = local_consistency(normed[b], src, tgt, idx, sigma, sigma_spat);
        const torch::Tensor eig = leading_eigenvector(M, so.num_iterations);
        const torch::Tensor w = eig / (eig.sum(-1, true) + 1e-6);
        const int64_t s = seeds.size(0);
        const torch::Tensor flat = idx.reshape({-1});
        const torch::Tensor hyp = weighted_procrustes(src.index_select(0, flat).view({s, k, 3}),
                                                      tgt.index_select(0, flat).view({s, k, 3}), w);
        int64_t best = 0;
        {
            torch::NoGradGuard no_grad;
            const torch::Tensor warped =
                transform_points(hyp.detach(), src.unsqueeze(0).expand({s, n, 3}).contiguous());
            const torch::Tensor fitness =
                ((warped - tgt.unsqueeze(0)).norm(2, -1) < so.inlier_threshold).sum(-1);
            best = fitness.argmax().item<int64_t>();
        }
        per_set.push_back(hyp[best]);
    }
    return torch::stack(per_set);
}

}  // namespace gmf::models
