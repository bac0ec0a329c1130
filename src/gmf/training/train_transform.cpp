// SPDX-License-Identifier: MIT
#include "gmf/training/train_transform.hpp"

#include <algorithm>
#include <vector>

#include "gmf/models/backbones/dgr.hpp"
#include "gmf/models/backbones/pointdsc.hpp"
#include "gmf/models/backbones/pointdsc_solver.hpp"
#include "gmf/models/backbones/regnet3d.hpp"
#include "gmf/models/nn/geometry.hpp"

namespace gmf::training {

namespace {

torch::Tensor pointdsc_training_transform(models::PointDSCImpl& net,
                                          const models::BackboneInput& input,
                                          const models::BackboneOutput& out) {
    const models::SeedSolverOptions& so = net.options.solver();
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
            per_set.push_back(models::weighted_svd_transform(input, out.logits)[b]);
            continue;
        }
        const torch::Tensor src = input.src[b], tgt = input.tgt[b];
        torch::Tensor seeds, idx;
        {
            torch::NoGradGuard no_grad;  // which rows take part is not differentiable
            seeds = std::get<1>(out.logits[b].detach().topk(num_seeds));
            idx = models::feature_knn(normed[b].detach(), seeds, k);  // [S, k]
        }
        const torch::Tensor M = models::local_consistency(normed[b], src, tgt, idx, net.sigma,
                                                          net.sigma_spat);
        const torch::Tensor eig = models::leading_eigenvector(M, so.num_iterations);
        const torch::Tensor w = eig / (eig.sum(-1, true) + 1e-6);
        const int64_t s = seeds.size(0);
        const torch::Tensor flat = idx.reshape({-1});
        const torch::Tensor hyp =
            models::weighted_procrustes(src.index_select(0, flat).view({s, k, 3}),
                                        tgt.index_select(0, flat).view({s, k, 3}), w);
        int64_t best = 0;
        {
            torch::NoGradGuard no_grad;
            const torch::Tensor warped = models::transform_points(
                hyp.detach(), src.unsqueeze(0).expand({s, n, 3}).contiguous());
            const torch::Tensor fitness =
                ((warped - tgt.unsqueeze(0)).norm(2, -1) < so.inlier_threshold).sum(-1);
            best = fitness.argmax().item<int64_t>();
        }
        per_set.push_back(hyp[best]);
    }
    return torch::stack(per_set);
}

}  // namespace

torch::Tensor training_transform(models::Backbone& backbone, const models::BackboneInput& input,
                                 const models::BackboneOutput& out) {
    if (auto* dsc = dynamic_cast<models::PointDSCImpl*>(&backbone)) {
        return pointdsc_training_transform(*dsc, input, out);
    }
    if (auto* regnet = dynamic_cast<models::RegNet3DImpl*>(&backbone)) {
        if (regnet->options.solver() == models::RegNet3DSolver::kRegression) {
            return out.T_regressed;
        }
    }
    if (auto* dgr = dynamic_cast<models::DGRImpl*>(&backbone)) {
        // DGR's own weighting (clipped sigmoid) through its float64 Procrustes, as its trainer.
        const torch::Tensor w = dgr->weights(out.logits);
        std::vector<torch::Tensor> per_set;
        for (int64_t b = 0; b < input.batch_size(); ++b) {
            per_set.push_back(
                models::weighted_procrustes_torch(input.src[b], input.tgt[b], w[b])
                    .to(input.src.scalar_type()));
        }
        return torch::stack(per_set);
    }
    return models::weighted_svd_transform(input, out.logits);
}

torch::Tensor training_weight_sum(models::Backbone& backbone, const models::BackboneOutput& out) {
    auto* dgr = dynamic_cast<models::DGRImpl*>(&backbone);
    if (!dgr) return {};
    return dgr->weights(out.logits.detach()).sum(1);
}

}  // namespace gmf::training
