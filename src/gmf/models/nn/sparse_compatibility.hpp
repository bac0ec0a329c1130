// SPDX-License-Identifier: MIT
// PointDSC's spatial compatibility β (spec §4) kept sparse: only its β > 0 entries, by row and by
// column, for the exact sparse attention (sparse_attention_function.hpp) and the graph features
// (graph_features.hpp). At 3DMatch's inlier ratios ~8 % of β is non-zero.
#pragma once

#include <torch/torch.h>

#include <cstdint>

namespace gmf::models {

// β > 0 of every set of a [B, N, N] compatibility in CSR form, and the same pattern transposed
// (columns), as tensors so that an autograd context can keep them. Offsets are global over the
// batch: the entries of set b are [row_ptr[b][0], row_ptr[b][N]).
struct SparseCompatibility {
    int64_t batch_size = 0;
    int64_t num_nodes = 0;
    torch::Tensor row_ptr;  // int64 [B, N + 1]
    torch::Tensor col;      // int32 [nnz], ascending within a row
    torch::Tensor val;      // float32 [nnz], β_oj > 0
    torch::Tensor col_ptr;  // int64 [B, N + 1], offsets into col_row / col_pos
    torch::Tensor col_row;  // int32 [nnz], the rows o of column j, ascending
    torch::Tensor col_pos;  // int64 [nnz], each column entry's index into col / val

    // From a dense β [B, N, N] (CPU; converted to float32), in parallel over rows and sets.
    static SparseCompatibility from_dense(const torch::Tensor& beta);
    // β of the end points src, tgt [B, N, 3] with the one-element σ_d, row by row without any
    // N×N tensor (pair_kernels.hpp; entries bit-identical to from_dense(spatial_compatibility(
    // pairwise_distance(src), pairwise_distance(tgt), σ_d))). The training step's β: the dense
    // form's [B, N, N, 3] differences and its N×N passes cost more than the sparse attention.
    static SparseCompatibility from_points(const torch::Tensor& src, const torch::Tensor& tgt,
                                           const torch::Tensor& sigma_d);
    bool defined() const { return row_ptr.defined(); }
    int64_t nonzeros() const { return col.defined() ? col.numel() : 0; }
    double density() const;  // nonzeros / (B N²)
};

}  // namespace gmf::models
