// SPDX-License-Identifier: MIT
// The memory-bounded form of compatibility_attention (nonlocal_block.hpp): the same function,
// evaluated tile by tile of query rows against a CompatibilityGraph instead of an N×N β.
// A sparse tile uses the exact sparse evaluation of sparse_attention_kernel.hpp (only the
// β > 0 entries are visited; the β = 0 keys enter through Σ_j v_j, see the derivation there);
// a dense tile runs the reference's operations on its [rows, N] block. Memory: the stored
// entries plus O(threads · tile_rows · N) scratch. CPU float32, inference only (no autograd).
#pragma once

#include <torch/torch.h>

#include "gmf/models/nn/compatibility_graph.hpp"

namespace gmf::models {

// q, k, v [B, H, D, N] and the graph of the same B and N -> message [B, H, D, N] with
// message_o = Σ_i softmax_i(β_oi · q_o·k_i / √D) v_i; equals
// compatibility_attention(q, k, v, graph.to_dense()) up to float32 rounding. Throws
// InvalidArgument when an input requires grad (there is no backward) or is not on the CPU.
torch::Tensor tiled_compatibility_attention(const torch::Tensor& q, const torch::Tensor& k,
                                            const torch::Tensor& v,
                                            const CompatibilityGraph& graph);

}  // namespace gmf::models
