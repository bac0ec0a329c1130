// SPDX-License-Identifier: MIT
#include "gmf/models/nn/compatibility_graph.hpp"

#include <ATen/Parallel.h>

#include <algorithm>
#include <limits>
#include <string>

#include "gmf/core/error.hpp"

namespace gmf::models {

namespace {

// One tile's entries, built by one thread into its reusable buffers, then copied to exact size
// (so no tile keeps vector growth slack: the stored entries are the bulk of the memory).
void build_compatibility_tile(const kernels::PointsSoA& src, const kernels::PointsSoA& tgt,
                              float sigma_d2, double max_density, kernels::RowScratch& scratch,
                              std::vector<int32_t>& col, std::vector<float>& val,
                              CompatibilityTile& tile) {
    const int64_t n = src.size();
    col.clear();
    val.clear();
    tile.row_ptr.reserve(static_cast<size_t>(tile.end - tile.begin + 1));
    tile.row_ptr.assign(1, 0);
    for (int64_t i = tile.begin; i < tile.end; ++i) {
        kernels::compatibility_row_sparse(src, tgt, i, sigma_d2, scratch, col, val);
        tile.row_ptr.push_back(static_cast<int64_t>(col.size()));
    }
    tile.nonzeros = static_cast<int64_t>(col.size());
    const double cells = static_cast<double>(tile.end - tile.begin) * static_cast<double>(n);
    tile.dense = static_cast<double>(tile.nonzeros) > max_density * cells;
    if (tile.dense) {
        tile.row_ptr.clear();
        tile.row_ptr.shrink_to_fit();
        return;
    }
    tile.col.assign(col.begin(), col.end());
    tile.val.assign(val.begin(), val.end());
}

kernels::PointsSoA soa_points(const torch::Tensor& points) {
    const torch::Tensor p = points.to(torch::kFloat32).contiguous();
    return kernels::to_soa(p.data_ptr<float>(), p.size(0));
}

}  // namespace

void CompatibilityTiling::validate() const {
    if (tile_rows < 1) {
        throw InvalidArgument("CompatibilityTiling.tile_rows = " + std::to_string(tile_rows) +
                              ": must be >= 1");
    }
    if (key_block < 1) {
        throw InvalidArgument("CompatibilityTiling.key_block = " + std::to_string(key_block) +
                              ": must be >= 1");
    }
    if (!(max_sparse_density >= 0 && max_sparse_density <= 1)) {
        throw InvalidArgument("CompatibilityTiling.max_sparse_density = " +
                              std::to_string(max_sparse_density) + ": must be in [0, 1]");
    }
}

CompatibilityGraph CompatibilityGraph::build(const torch::Tensor& src, const torch::Tensor& tgt,
                                             const torch::Tensor& sigma_d,
                                             const CompatibilityTiling& tiling) {
    tiling.validate();
    if (src.dim() != 3 || src.size(2) != 3 || src.sizes() != tgt.sizes()) {
        throw InvalidArgument("CompatibilityGraph: src and tgt must be [B, N, 3] of one shape");
    }
    if (!src.device().is_cpu() || !tgt.device().is_cpu()) {
        throw InvalidArgument("CompatibilityGraph: the tiled β is CPU-only, got points on " +
                              src.device().str());
    }
    if (src.size(1) > std::numeric_limits<int32_t>::max()) {
        throw InvalidArgument("CompatibilityGraph: N = " + std::to_string(src.size(1)) +
                              " exceeds the int32 key index");
    }
    CompatibilityGraph g;
    g.num_nodes_ = src.size(1);
    g.tiling_ = tiling;
    // σ_d² rounded in float32, as sigma_d.pow(2) in spatial_compatibility.
    const float sigma = sigma_d.detach().cpu().to(torch::kFloat32).item<float>();
    g.sigma_d2_ = sigma * sigma;
    const int64_t batch = src.size(0);
    const int64_t n = g.num_nodes_;
    std::vector<std::pair<int64_t, int64_t>> jobs;  // (set, tile)
    for (int64_t b = 0; b < batch; ++b) {
        g.src_.push_back(soa_points(src[b]));
        g.tgt_.push_back(soa_points(tgt[b]));
        std::vector<CompatibilityTile> tiles;
        for (int64_t begin = 0; begin < n; begin += tiling.tile_rows) {
            CompatibilityTile t;
            t.begin = begin;
            t.end = std::min(n, begin + tiling.tile_rows);
            tiles.push_back(std::move(t));
            jobs.emplace_back(b, static_cast<int64_t>(tiles.size()) - 1);
        }
        g.tiles_.push_back(std::move(tiles));
    }
    const auto num_jobs = static_cast<int64_t>(jobs.size());
#pragma omp parallel num_threads(at::get_num_threads())
    {
        kernels::RowScratch scratch;
        std::vector<int32_t> col;
        std::vector<float> val;
#pragma omp for schedule(dynamic, 1)
        for (int64_t j = 0; j < num_jobs; ++j) {
            const auto [b, t] = jobs[static_cast<size_t>(j)];
            build_compatibility_tile(g.src_[b], g.tgt_[b], g.sigma_d2_, tiling.max_sparse_density,
                                     scratch, col, val, g.tiles_[b][t]);
        }
    }
    return g;
}

torch::Tensor CompatibilityGraph::dense_rows(int64_t b, int64_t begin, int64_t end) const {
    require(b >= 0 && b < batch_size() && 0 <= begin && begin <= end && end <= num_nodes_,
            "CompatibilityGraph::dense_rows: rows [", begin, ", ", end, ") of set ", b,
            " out of range");
    torch::Tensor out = torch::empty({end - begin, num_nodes_}, torch::kFloat32);
    float* o = out.data_ptr<float>();
    at::parallel_for(begin, end, 16, [&](int64_t lo, int64_t hi) {
        for (int64_t i = lo; i < hi; ++i) {
            kernels::compatibility_row(src_[b], tgt_[b], i, sigma_d2_,
                                       o + (i - begin) * num_nodes_);
        }
    });
    return out;
}

torch::Tensor CompatibilityGraph::to_dense() const {
    std::vector<torch::Tensor> sets;
    for (int64_t b = 0; b < batch_size(); ++b) {
        torch::Tensor m = torch::zeros({num_nodes_, num_nodes_}, torch::kFloat32);
        float* out = m.data_ptr<float>();
        for (const CompatibilityTile& t : tiles_[b]) {
            if (t.dense) {
                m.narrow(0, t.begin, t.end - t.begin).copy_(dense_rows(b, t.begin, t.end));
                continue;
            }
            for (int64_t r = 0; r < t.end - t.begin; ++r) {
                for (int64_t p = t.row_ptr[r]; p < t.row_ptr[r + 1]; ++p) {
                    out[(t.begin + r) * num_nodes_ + t.col[p]] = t.val[p];
                }
            }
        }
        sets.push_back(m);
    }
    return torch::stack(sets);
}

int64_t CompatibilityGraph::nonzeros() const {
    int64_t total = 0;
    for (const auto& set : tiles_) {
        for (const CompatibilityTile& t : set) total += t.nonzeros;
    }
    return total;
}

double CompatibilityGraph::density() const {
    const double cells = static_cast<double>(batch_size()) * static_cast<double>(num_nodes_) *
                         static_cast<double>(num_nodes_);
    return cells > 0 ? static_cast<double>(nonzeros()) / cells : 0.0;
}

int64_t CompatibilityGraph::stored_bytes() const {
    int64_t total = 0;
    for (const auto& set : tiles_) {
        for (const CompatibilityTile& t : set) {
            total += static_cast<int64_t>(t.row_ptr.capacity() * sizeof(int64_t) +
                                          t.col.capacity() * sizeof(int32_t) +
                                          t.val.capacity() * sizeof(float));
        }
    }
    return total;
}

int64_t CompatibilityGraph::dense_tiles() const {
    int64_t total = 0;
    for (const auto& set : tiles_) {
        for (const CompatibilityTile& t : set) total += t.dense ? 1 : 0;
    }
    return total;
}

}  // namespace gmf::models
