// SPDX-License-Identifier: MIT
// PointDSC's spatial compatibility β (spec §4) without the N×N matrix: built in row tiles of
// query rows, each tile stored as the entries β_ij > 0 in CSR form (8 bytes per entry) or, when
// it is denser than CompatibilityTiling::max_sparse_density, as nothing at all (its rows are
// recomputed from the points when needed). The entries are bit-identical to
// spatial_compatibility(pairwise_distance(src), pairwise_distance(tgt), σ_d) (pair_kernels.hpp).
// CPU, float32; no autograd (the reference treats β as data).
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <vector>

#include "gmf/models/nn/pair_kernels.hpp"

namespace gmf::models {

struct CompatibilityTiling {
    // Query rows per tile: β is built, stored and attended to tile by tile. 128 rows of
    // N = 50 000 keys are 25 MB of dense scratch per thread at most.
    int64_t tile_rows = 128;
    // Keys per cache block in the sparse attention kernel: 1024 rows of K (or V) at D = 128 are
    // 512 KiB, which stays in a core's L2 while a tile's rows reuse it.
    int64_t key_block = 1024;
    // A tile with a larger fraction of β > 0 entries is attended densely (two GEMMs on its
    // tile_rows × N block): at high density the GEMMs beat the gathers. 3DMatch-like sets
    // (σ_d = 0.1 m) have ~8 %; set 0 to force dense tiles, 1 to force sparse ones.
    double max_sparse_density = 0.5;
    void validate() const;  // throws InvalidArgument naming the field
};

struct CompatibilityTile {
    int64_t begin = 0;  // query rows [begin, end)
    int64_t end = 0;
    bool dense = false;            // true: no entries stored, rows recomputed from the points
    int64_t nonzeros = 0;          // β > 0 entries in these rows (stored or not)
    std::vector<int64_t> row_ptr;  // [end − begin + 1] offsets into col/val (sparse tiles)
    std::vector<int32_t> col;      // key j of each entry, ascending within a row
    std::vector<float> val;        // β_ij > 0
};

class CompatibilityGraph {
   public:
    CompatibilityGraph() = default;
    // β of every set of src, tgt [B, N, 3] (CPU float32; other dtypes are converted) with the
    // one-element σ_d tensor, tile by tile, the tiles built in parallel (at::get_num_threads()).
    static CompatibilityGraph build(const torch::Tensor& src, const torch::Tensor& tgt,
                                    const torch::Tensor& sigma_d,
                                    const CompatibilityTiling& tiling = {});

    int64_t batch_size() const { return static_cast<int64_t>(tiles_.size()); }
    int64_t num_nodes() const { return num_nodes_; }
    const CompatibilityTiling& tiling() const { return tiling_; }
    const std::vector<CompatibilityTile>& tiles(int64_t b) const { return tiles_.at(b); }

    // Rows [begin, end) of set b's β as a dense [end − begin, N] float32 tensor.
    torch::Tensor dense_rows(int64_t b, int64_t begin, int64_t end) const;
    // The whole [B, N, N] matrix (for tests; O(N²) memory).
    torch::Tensor to_dense() const;

    int64_t nonzeros() const;      // β > 0 entries over all sets (stored or not)
    double density() const;        // nonzeros / (B N²)
    int64_t stored_bytes() const;  // memory held by the stored entries
    int64_t dense_tiles() const;   // tiles evaluated densely

   private:
    int64_t num_nodes_ = 0;
    float sigma_d2_ = 0;
    CompatibilityTiling tiling_;
    std::vector<kernels::PointsSoA> src_, tgt_;          // per set
    std::vector<std::vector<CompatibilityTile>> tiles_;  // per set
};

}  // namespace gmf::models
