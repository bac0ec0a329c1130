// SPDX-License-Identifier: MIT
// Training through the exact sparse form of PointDSC's compatibility-weighted attention: the same
// function as compatibility_attention(q, k, v, β) (nonlocal_block.hpp), with autograd, visiting
// only the β > 0 entries in the forward and in the backward.
//
// Forward: sparse_attention_kernel.hpp (the zero-β keys collapse to one weight c_o per row; see
// the derivation there), which also exports m_o, Z_o, c_o and e_oj for the backward.
// Backward, with p_oj = e_oj / Z_o the softmax weight (p_oj = a_o := c_o / Z_o for every j ∉ S_o)
// and g_o = ∂L/∂message_o:
//   ∂L/∂v_j  = Σ_o p_oj g_o = Σ_{o : j∈S_o} (p_oj − a_o) g_o + Σ_o a_o g_o
//              (a sparse part over column j of the pattern plus one rank-1 term R = Σ_o a_o g_o; a
//              column with more than half its entries stored sums Σ_{o : j∉S_o} a_o g_o over its
//              gaps instead, so that no term is added and subtracted again),
//   ∂L/∂l_oj = p_oj (g_o·v_j − g_o·message_o); only j ∈ S_o matter: where β_oj = 0 the logit is
//              the constant 0 and passes no gradient on,
//   ∂L/∂s_oj = β_oj ∂L/∂l_oj   (s_oj = q_o·k_j, l_oj = β_oj s_oj / √D),
//   ∂L/∂q_o  = Σ_{j∈S_o} ∂L/∂s_oj k_j / √D,   ∂L/∂k_j = Σ_{o : j∈S_o} ∂L/∂s_oj q_o / √D.
// Rows of the pattern give dq, its columns (a transposed copy built once per step) dk and dv, so
// every output row is a gather and no two threads write one row. β gets no gradient: it is
// computed from the input coordinates under NoGradGuard (PointDSCImpl::compatibility), as the
// reference treats it.
//
// Cost: O(nnz · D) for the forward and the backward against O(N² D) for the dense form, and O(nnz)
// saved floats instead of [B, H, N, N] softmax weights. Hand-written because no library offers
// this softmax: torch's sparse tensors have no softmax in which a missing entry counts as a logit
// 0, and a masked dense softmax is O(N²) again.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <vector>

#include "gmf/models/nn/sparse_compatibility.hpp"

namespace gmf::models {

struct SparseAttentionOptions {
    // Query rows per parallel job (forward and backward); cache blocking of keys as the tiled
    // form's CompatibilityTiling::key_block.
    int64_t row_block = 64;
    int64_t key_block = 1024;
    void validate() const;  // throws InvalidArgument naming the field
};

// q, k, v [B, H, D, N] (float32, CPU), β in `pattern` -> message [B, H, D, N], differentiable in
// q, k and v. Equals compatibility_attention(q, k, v, β) up to float32 rounding, and so do its
// gradients. Throws InvalidArgument on shapes or devices it does not take.
torch::Tensor sparse_compatibility_attention(const torch::Tensor& q, const torch::Tensor& k,
                                             const torch::Tensor& v,
                                             const SparseCompatibility& pattern,
                                             const SparseAttentionOptions& options = {});

}  // namespace gmf::models
