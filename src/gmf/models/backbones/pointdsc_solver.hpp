// SPDX-License-Identifier: MIT
// PointDSC's test-time solver (spec §4) for one correspondence set: seeds by NMS on the logits,
// k feature-space neighbours per seed, local spectral matching (feature ⊙ spatial consistency,
// power iteration), weighted Procrustes per seed, the hypothesis with most inliers, and the
// post-refinement. Each stage is a function so that a tiled or sparse form can replace it.
#pragma once

#include <torch/torch.h>

#include <string>

namespace gmf::models {

struct SeedSolverOptions {
    double inlier_threshold = 0.10;  // τ, m: seed fitness and inlier labels (spec §4, §6)
    double nms_radius = 0.10;        // m, seeds suppress lower scores within this radius
    double seed_ratio = 0.1;         // at most int(seed_ratio · N) seeds
    int64_t k = 40;                  // neighbours per seed, min(k, N − 1) is used
    int64_t num_iterations = 10;     // power iterations (early exit when converged)
    int64_t refine_iterations = 20;  // post-refinement passes at most
    double refine_threshold = 0.10;  // m; the reference uses 1.2 m on KITTI
    // Bound on the elements of one S×N intermediate (the seeds' feature distances, the
    // hypotheses' residuals): larger ones are computed in tiles of seed rows, so memory stays
    // O(tile + N) at any N. Results do not depend on it (2^22 floats = 16 MiB).
    int64_t tile_elements = int64_t{1} << 22;
    void validate() const;  // throws InvalidArgument naming the field
};

struct SeedSolution {
    torch::Tensor seeds;           // [S] int64 indices into the set, in NMS rank order
    torch::Tensor knn_idx;         // [S, k] int64 feature neighbours of each seed (self excluded)
    torch::Tensor local_M;         // [S, k, k] feature ⊙ spatial consistency, zero diagonal
    torch::Tensor leading_eig;     // [S, k] power-iteration result (unit norm, before /Σ)
    torch::Tensor seed_trans;      // [S, 4, 4] weighted-Procrustes hypothesis per seed
    torch::Tensor seed_fitness;    // [S] fraction of the set with residual < τ
    int64_t best_seed = -1;        // position in `seeds` of the first best hypothesis
    torch::Tensor initial_trans;   // [4, 4] the best hypothesis
    torch::Tensor initial_labels;  // [N] bool residual < τ under initial_trans (reference labels)
    torch::Tensor final_trans;     // [4, 4] after post-refinement
    torch::Tensor refined_labels;  // [N] bool residual < τ under final_trans
    int64_t power_iterations = 0;  // iterations run
    int64_t refine_solves = 0;     // weighted least-squares solves in the post-refinement
    bool valid = false;
    std::string reason;  // why not valid
};

// Seeds by parallel NMS: i is a local maximum when no j within `radius` (by src_dist [N, N])
// scores higher; rank scores[i] · is_local_max[i] (suppressed entries score 0, so they rank above
// negative logits) and keep the first max_num. Returns [min(max_num, N)] int64.
torch::Tensor pick_seeds(const torch::Tensor& src_dist, const torch::Tensor& scores, double radius,
                         int64_t max_num);

// The same seeds from the points src [N, 3] instead of an N×N distance matrix: each point's
// local-maximum test runs over one row of distances at a time (pair_kernels.hpp), with the same
// float32 distances and comparisons, so the result is identical. O(N) memory, O(N²) time.
torch::Tensor pick_seeds_from_points(const torch::Tensor& src, const torch::Tensor& scores,
                                     double radius, int64_t max_num);

// For each row index r: the k nearest of the L2-normalised features f [N, C] under 2 − 2 f_r·f_j,
// the first of the k + 1 nearest (the row itself) dropped. rows [S] -> [S, k] int64. With
// tile_elements > 0, the S×N distances are computed in tiles of at most that many elements.
torch::Tensor feature_knn(const torch::Tensor& normed_features, const torch::Tensor& rows,
                          int64_t k, int64_t tile_elements = 0);

// PointDSC's feature similarity for the spectral-matching loss (spec §4): normed_features
// [B, N, C] -> M [B, N, N], M_ij = clamp(1 − (1 − f̂_i·f̂_j)/σ², 0, 1) with a zero diagonal;
// differentiable in the features and in the learnable σ (a one-element tensor). O(N²) memory.
torch::Tensor feature_similarity(const torch::Tensor& normed_features, const torch::Tensor& sigma);

// The local compatibility matrix per neighbourhood idx [S, k]: clamp(1 − (1 − f_i·f_j)/σ², 0) ⊙
// clamp(1 − (d^P_ij − d^Q_ij)²/σ_d², 0) with a zero diagonal -> [S, k, k]. sigma and sigma_d are
// one-element tensors (PointDSC's learnable `sigma` and `sigma_spat`).
torch::Tensor local_consistency(const torch::Tensor& normed_features, const torch::Tensor& src,
                                const torch::Tensor& tgt, const torch::Tensor& idx,
                                const torch::Tensor& sigma, const torch::Tensor& sigma_d);

// Leading eigenvector of each M [S, k, k] by power iteration from ones, normalised with +1e-6,
// stopping early once an iterate is allclose to the previous one (over all S at once).
torch::Tensor leading_eigenvector(const torch::Tensor& M, int64_t num_iterations,
                                  int64_t* iterations_run = nullptr);

// Re-fits T [4, 4] on the current inliers (residual < threshold) with weights 1/(1 + (d/thr)²)
// until the inlier count stops changing, at most max_passes solves.
torch::Tensor post_refinement(const torch::Tensor& T, const torch::Tensor& src,
                              const torch::Tensor& tgt, double threshold, int64_t max_passes,
                              int64_t* solves = nullptr);

// The whole solver on one set: logits [N], normed_features [N, C], src, tgt [N, 3], src_dist
// [N, N] (the same matrix β was built from) or undefined: then the NMS works from src row by row
// (pick_seeds_from_points) and nothing N×N is formed.
SeedSolution solve_seeds(const torch::Tensor& logits, const torch::Tensor& normed_features,
                         const torch::Tensor& src, const torch::Tensor& tgt,
                         const torch::Tensor& src_dist, const torch::Tensor& sigma,
                         const torch::Tensor& sigma_d, const SeedSolverOptions& options = {});

}  // namespace gmf::models
