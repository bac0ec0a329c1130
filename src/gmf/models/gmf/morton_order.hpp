// SPDX-License-Identifier: MIT
// A spatial order for LCPE (issue 4 item 6a, beyond the paper). The paper's LCPE convolves F_p
// along the correspondence index, whose order is whatever the matcher produced, so a token's
// "neighbours" are arbitrary. Here each set is sorted by the Morton (Z-order) code of its source
// points, quantised to 21 bits per axis in the set's own bounding box (translation- and
// scale-free), so neighbours in the sequence are mostly neighbours in space; LCPE runs in that
// order and its output is put back in the input order. Ties (equal source codes) are broken by
// the target points' codes, then by index, so permuting a set's correspondences permutes the
// result (exactly, unless two correspondences have equal quantised source *and* target points, in
// which case they are the same correspondence up to 2⁻²¹ of the box and their order does not
// change anything either).
#pragma once

#include <torch/torch.h>

#include <cstdint>

namespace gmf::models {

// The 63-bit Morton code of a point quantised to 21 bits per axis: bit 3k + d is bit k of axis d.
std::uint64_t morton_code(std::uint32_t x, std::uint32_t y, std::uint32_t z);

struct MortonOrder {
    torch::Tensor order;    // [B, N] int64: order[b][k] = index of the k-th correspondence in Z-order
    torch::Tensor inverse;  // [B, N] int64: inverse[b][order[b][k]] = k
};

// src, tgt [B, N, 3] (any floating dtype, any device) -> the order of each set, on src's device.
MortonOrder morton_order(const torch::Tensor& src, const torch::Tensor& tgt);

// t [B, N, C] gathered along N: permute_tokens(t, order) is t in Z-order, and
// permute_tokens(·, inverse) undoes it.
torch::Tensor permute_tokens(const torch::Tensor& t, const torch::Tensor& order);

}  // namespace gmf::models
