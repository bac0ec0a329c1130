// SPDX-License-Identifier: MIT
#include "gmf/models/backbones/pointdsc_solver.hpp"

#include <algorithm>
#include <cstdlib>

#include "gmf/core/error.hpp"
#include "gmf/models/nn/geometry.hpp"

namespace gmf::models {

namespace {

// Residuals ‖R p_i + t − q_i‖ of every hypothesis T [S, 4, 4] on the set: [S, N].
torch::Tensor hypothesis_residuals(const torch::Tensor& T, const torch::Tensor& src,
                                   const torch::Tensor& tgt) {
    const torch::Tensor R = T.narrow(1, 0, 3).narrow(2, 0, 3);
    const torch::Tensor t = T.narrow(1, 0, 3).narrow(2, 3, 1);
    const torch::Tensor pred = (torch::einsum("snm,mk->snk", {R, src.t()}) + t).permute({0, 2, 1});
    return torch::frobenius_norm(pred - tgt.unsqueeze(0), {-1});
}

torch::Tensor residuals(const torch::Tensor& T, const torch::Tensor& src,
                        const torch::Tensor& tgt) {
    const torch::Tensor warped = transform_points(T.unsqueeze(0), src.unsqueeze(0)).squeeze(0);
    return torch::frobenius_norm(warped - tgt, {-1});
}

}  // namespace

void SeedSolverOptions::validate() const {
    const auto fail = [](const std::string& field, double value, const std::string& why) {
        throw InvalidArgument("SeedSolverOptions." + field + " = " + std::to_string(value) + ": " +
                              why);
    };
    if (!(inlier_threshold > 0)) fail("inlier_threshold", inlier_threshold, "must be > 0 (m)");
    if (!(nms_radius >= 0)) fail("nms_radius", nms_radius, "must be >= 0 (m)");
    if (!(seed_ratio > 0 && seed_ratio <= 1)) fail("seed_ratio", seed_ratio, "must be in (0, 1]");
    if (k < 1) fail("k", static_cast<double>(k), "must be >= 1");
    if (num_iterations < 1) fail("num_iterations", static_cast<double>(num_iterations), ">= 1");
    if (refine_iterations < 0) {
        fail("refine_iterations", static_cast<double>(refine_iterations), "must be >= 0");
    }
    if (!(refine_threshold > 0)) fail("refine_threshold", refine_threshold, "must be > 0 (m)");
}

torch::Tensor pick_seeds(const torch::Tensor& src_dist, const torch::Tensor& scores, double radius,
                         int64_t max_num) {
    // relation[i][j] = s_i >= s_j, or j is outside i's radius.
    const torch::Tensor relation =
        (scores.unsqueeze(1) >= scores.unsqueeze(0)).logical_or(src_dist >= radius);
    const torch::Tensor is_local_max = relation.all(-1).to(scores.scalar_type());
    const int64_t n = std::min<int64_t>(max_num, scores.size(0));
    return torch::argsort(scores * is_local_max, 0, /*descending=*/true).narrow(0, 0, n);
}

torch::Tensor feature_knn(const torch::Tensor& normed_features, const torch::Tensor& rows,
                          int64_t k) {
    // Only the seed rows of the reference's N×N distance matrix: the same entries, O(S·N).
    const torch::Tensor inner =
        2 * normed_features.index_select(0, rows).matmul(normed_features.t());
    const torch::Tensor distance = 2 - inner;
    const torch::Tensor idx = std::get<1>(distance.topk(k + 1, -1, /*largest=*/false));
    return idx.narrow(1, 1, k);
}

torch::Tensor feature_similarity(const torch::Tensor& normed_features, const torch::Tensor& sigma) {
    torch::Tensor M = normed_features.matmul(normed_features.transpose(1, 2));
    M = torch::clamp(1 - (1 - M) / sigma.pow(2), 0.0, 1.0);
    // In place is safe for autograd: clamp's backward keeps its input, not its output.
    M.diagonal(0, 1, 2).zero_();
    return M;
}

torch::Tensor local_consistency(const torch::Tensor& normed_features, const torch::Tensor& src,
                                const torch::Tensor& tgt, const torch::Tensor& idx,
                                const torch::Tensor& sigma, const torch::Tensor& sigma_d) {
    const int64_t s = idx.size(0);
    const int64_t k = idx.size(1);
    const torch::Tensor flat = idx.reshape({-1});
    const torch::Tensor f = normed_features.index_select(0, flat).view({s, k, -1});
    const torch::Tensor feature_M =
        torch::clamp_min(1 - (1 - f.matmul(f.transpose(1, 2))) / sigma.pow(2), 0.0);

    // Distances as the reference writes them here (sum of squares, then ^0.5), not as a norm.
    const auto local_dist = [&](const torch::Tensor& pts) {
        const torch::Tensor p = pts.index_select(0, flat).view({s, k, 3});
        return (p.unsqueeze(2) - p.unsqueeze(1)).pow(2).sum(-1).pow(0.5);
    };
    const torch::Tensor d = local_dist(src) - local_dist(tgt);
    const torch::Tensor spatial_M = torch::clamp_min(1 - d.pow(2) / sigma_d.pow(2), 0.0);

    torch::Tensor M = feature_M * spatial_M;
    M.diagonal(0, 1, 2).zero_();
    return M;
}

torch::Tensor leading_eigenvector(const torch::Tensor& M, int64_t num_iterations,
                                  int64_t* iterations_run) {
    torch::Tensor v = torch::ones_like(M.narrow(2, 0, 1));  // [S, k, 1]
    torch::Tensor last = v;
    int64_t run = 0;
    for (int64_t i = 0; i < num_iterations; ++i) {
        v = torch::bmm(M, v);
        v = v / (torch::frobenius_norm(v, {1}, /*keepdim=*/true) + 1e-6);
        ++run;
        if (torch::allclose(v, last)) break;
        last = v;
    }
    if (iterations_run) *iterations_run = run;
    return v.squeeze(-1);
}

torch::Tensor post_refinement(const torch::Tensor& T, const torch::Tensor& src,
                              const torch::Tensor& tgt, double threshold, int64_t max_passes,
                              int64_t* solves) {
    torch::Tensor current = T;
    int64_t previous_inliers = 0;
    int64_t run = 0;
    for (int64_t pass = 0; pass < max_passes; ++pass) {
        const torch::Tensor dist = residuals(current, src, tgt);
        const torch::Tensor inlier = dist < threshold;
        const int64_t inliers = inlier.sum().item<int64_t>();
        if (inliers == previous_inliers) break;
        previous_inliers = inliers;
        // Cauchy-like weights on the current inliers (the reference's choice).
        const torch::Tensor w = torch::reciprocal(1 + (dist / threshold).pow(2));
        current =
            weighted_procrustes(src.index({inlier}).unsqueeze(0), tgt.index({inlier}).unsqueeze(0),
                                w.index({inlier}).unsqueeze(0))
                .squeeze(0);
        ++run;
    }
    if (solves) *solves = run;
    return current;
}

SeedSolution solve_seeds(const torch::Tensor& logits, const torch::Tensor& normed_features,
                         const torch::Tensor& src, const torch::Tensor& tgt,
                         const torch::Tensor& src_dist, const torch::Tensor& sigma,
                         const torch::Tensor& sigma_d, const SeedSolverOptions& options) {
    options.validate();
    SeedSolution out;
    const int64_t n = logits.size(0);
    const auto max_seeds = static_cast<int64_t>(static_cast<double>(n) * options.seed_ratio);
    const int64_t k = std::min<int64_t>(options.k, n - 1);
    const torch::Tensor identity = torch::eye(4, src.options());
    out.initial_trans = out.final_trans = identity;
    out.initial_labels = out.refined_labels = torch::zeros({n}, src.options().dtype(torch::kBool));
    if (k < 3 || max_seeds < 1) {
        out.reason = "PointDSC solver: " + std::to_string(n) +
                     " correspondences give no hypothesis (need >= 4 and >= 1/seed_ratio)";
        return out;
    }

    out.seeds = pick_seeds(src_dist, logits, options.nms_radius, max_seeds);
    out.knn_idx = feature_knn(normed_features, out.seeds, k);
    out.local_M = local_consistency(normed_features, src, tgt, out.knn_idx, sigma, sigma_d);
    out.leading_eig =
        leading_eigenvector(out.local_M, options.num_iterations, &out.power_iterations);
    const torch::Tensor weights = out.leading_eig / (out.leading_eig.sum(-1, true) + 1e-6);

    const int64_t s = out.seeds.size(0);
    const torch::Tensor flat = out.knn_idx.reshape({-1});
    out.seed_trans = weighted_procrustes(src.index_select(0, flat).view({s, k, 3}),
                                         tgt.index_select(0, flat).view({s, k, 3}), weights);

    const torch::Tensor dist = hypothesis_residuals(out.seed_trans, src, tgt);  // [S, N]
    out.seed_fitness = (dist < options.inlier_threshold).to(src.scalar_type()).mean(-1);
    out.best_seed = out.seed_fitness.argmax().item<int64_t>();
    out.initial_trans = out.seed_trans[out.best_seed];
    out.initial_labels = dist[out.best_seed] < options.inlier_threshold;

    out.final_trans = post_refinement(out.initial_trans, src, tgt, options.refine_threshold,
                                      options.refine_iterations, &out.refine_solves);
    out.refined_labels = residuals(out.final_trans, src, tgt) < options.inlier_threshold;
    out.valid = true;
    return out;
}

}  // namespace gmf::models
