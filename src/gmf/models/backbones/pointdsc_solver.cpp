// SPDX-License-Identifier: MIT
#include "gmf/models/backbones/pointdsc_solver.hpp"

#include <algorithm>
#include <cstdlib>
#include <vector>

#include "gmf/core/error.hpp"
#include "gmf/models/nn/geometry.hpp"
#include "gmf/models/nn/pair_kernels.hpp"

namespace gmf::models {

namespace {

// Residuals ‖R p_i + t − q_i‖ of every hypothesis T [S, 4, 4] on the set: [S, N]. The reference
// takes the norm of (R p + t)ᵀ − q over a permuted, strided xyz axis, which is slow; on the CPU the
// same float32 operations run row by row on the contiguous [S, 3, N] prediction instead
// (pair_kernels.hpp; torch's norm fuses the squares the same way), giving identical values.
torch::Tensor hypothesis_residuals(const torch::Tensor& T, const torch::Tensor& src,
                                   const torch::Tensor& tgt) {
    const torch::Tensor R = T.narrow(1, 0, 3).narrow(2, 0, 3);
    const torch::Tensor t = T.narrow(1, 0, 3).narrow(2, 3, 1);
    const torch::Tensor pred = torch::einsum("snm,mk->snk", {R, src.t()}) + t;  // [S, 3, N]
    if (!pred.device().is_cpu() || pred.scalar_type() != torch::kFloat32) {
        return torch::frobenius_norm(pred.permute({0, 2, 1}) - tgt.unsqueeze(0), {-1});
    }
    const torch::Tensor p = pred.contiguous();
    const torch::Tensor q = tgt.contiguous();
    const int64_t s = p.size(0), n = p.size(2);
    const kernels::PointsSoA target = kernels::to_soa(q.data_ptr<float>(), n);
    torch::Tensor out = torch::empty({s, n}, p.options());
    const float* pp = p.data_ptr<float>();
    float* op = out.data_ptr<float>();
    at::parallel_for(0, s, 8, [&](int64_t begin, int64_t end) {
        for (int64_t h = begin; h < end; ++h) {
            const float* row = pp + h * 3 * n;
            kernels::residual_row(row, row + n, row + 2 * n, target, op + h * n);
        }
    });
    return out;
}

// Rows per tile so that rows × n stays within tile_elements (all rows when tile_elements ≤ 0).
int64_t solver_tile_rows(int64_t rows, int64_t n, int64_t tile_elements) {
    if (tile_elements <= 0) return std::max<int64_t>(rows, 1);
    return std::clamp<int64_t>(tile_elements / std::max<int64_t>(n, 1), 1,
                               std::max<int64_t>(rows, 1));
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
    if (tile_elements < 1)
        fail("tile_elements", static_cast<double>(tile_elements), "must be >= 1");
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

torch::Tensor pick_seeds_from_points(const torch::Tensor& src, const torch::Tensor& scores,
                                     double radius, int64_t max_num) {
    require(
        src.dim() == 2 && src.size(1) == 3 && scores.dim() == 1 && scores.size(0) == src.size(0),
        "pick_seeds_from_points: src [N, 3] and scores [N], got ", src.sizes(), " and ",
        scores.sizes());
    const int64_t n = src.size(0);
    const torch::Tensor s = scores.detach().to(torch::kCPU, torch::kFloat32).contiguous();
    const torch::Tensor p = src.detach().to(torch::kCPU, torch::kFloat32).contiguous();
    const kernels::PointsSoA points = kernels::to_soa(p.data_ptr<float>(), n);
    // The dense relation compares the float32 distances with the radius as a float32 scalar.
    const auto r = static_cast<float>(radius);
    torch::Tensor is_local_max = torch::empty({n}, torch::kFloat32);
    float* out = is_local_max.data_ptr<float>();
    const float* sp = s.data_ptr<float>();
#pragma omp parallel num_threads(at::get_num_threads())
    {
        std::vector<float> scratch(static_cast<size_t>(n));
#pragma omp for schedule(dynamic, 64)
        for (int64_t i = 0; i < n; ++i) {
            out[i] = kernels::is_local_max(points, sp, i, r, scratch.data()) ? 1.0f : 0.0f;
        }
    }
    is_local_max = is_local_max.to(scores.device(), scores.scalar_type());
    const int64_t count = std::min<int64_t>(max_num, n);
    return torch::argsort(scores * is_local_max, 0, /*descending=*/true).narrow(0, 0, count);
}

torch::Tensor feature_knn(const torch::Tensor& normed_features, const torch::Tensor& rows,
                          int64_t k, int64_t tile_elements) {
    // Only the seed rows of the reference's N×N distance matrix: the same entries, O(S·N), in
    // tiles of seed rows.
    const int64_t s = rows.size(0);
    const int64_t step = solver_tile_rows(s, normed_features.size(0), tile_elements);
    std::vector<torch::Tensor> parts;
    for (int64_t begin = 0; begin < s; begin += step) {
        const torch::Tensor tile_rows = rows.narrow(0, begin, std::min(step, s - begin));
        const torch::Tensor inner =
            2 * normed_features.index_select(0, tile_rows).matmul(normed_features.t());
        const torch::Tensor distance = 2 - inner;
        const torch::Tensor idx = std::get<1>(distance.topk(k + 1, -1, /*largest=*/false));
        parts.push_back(idx.narrow(1, 1, k));
    }
    return parts.size() == 1 ? parts[0] : torch::cat(parts);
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

    out.seeds = src_dist.defined()
                    ? pick_seeds(src_dist, logits, options.nms_radius, max_seeds)
                    : pick_seeds_from_points(src, logits, options.nms_radius, max_seeds);
    out.knn_idx = feature_knn(normed_features, out.seeds, k, options.tile_elements);
    out.local_M = local_consistency(normed_features, src, tgt, out.knn_idx, sigma, sigma_d);
    out.leading_eig =
        leading_eigenvector(out.local_M, options.num_iterations, &out.power_iterations);
    const torch::Tensor weights = out.leading_eig / (out.leading_eig.sum(-1, true) + 1e-6);

    const int64_t s = out.seeds.size(0);
    const torch::Tensor flat = out.knn_idx.reshape({-1});
    out.seed_trans = weighted_procrustes(src.index_select(0, flat).view({s, k, 3}),
                                         tgt.index_select(0, flat).view({s, k, 3}), weights);

    // Residuals [S, N] of every hypothesis, in tiles of hypotheses; the best one's labels come
    // from the same tile computation as its fitness.
    const int64_t step = solver_tile_rows(s, n, options.tile_elements);
    const auto tile_residuals = [&](int64_t begin) {
        return hypothesis_residuals(out.seed_trans.narrow(0, begin, std::min(step, s - begin)), src,
                                    tgt);
    };
    std::vector<torch::Tensor> fitness;
    torch::Tensor last;  // the last tile's residuals, kept for the labels (one tile at small N)
    for (int64_t begin = 0; begin < s; begin += step) {
        last = tile_residuals(begin);
        fitness.push_back((last < options.inlier_threshold).to(src.scalar_type()).mean(-1));
    }
    out.seed_fitness = fitness.size() == 1 ? fitness[0] : torch::cat(fitness);
    out.best_seed = out.seed_fitness.argmax().item<int64_t>();
    out.initial_trans = out.seed_trans[out.best_seed];
    const int64_t best_tile = out.best_seed / step * step;
    const torch::Tensor best_dist = best_tile + step >= s ? last : tile_residuals(best_tile);
    out.initial_labels = best_dist[out.best_seed - best_tile] < options.inlier_threshold;

    out.final_trans = post_refinement(out.initial_trans, src, tgt, options.refine_threshold,
                                      options.refine_iterations, &out.refine_solves);
    out.refined_labels = residuals(out.final_trans, src, tgt) < options.inlier_threshold;
    out.valid = true;
    return out;
}

}  // namespace gmf::models
