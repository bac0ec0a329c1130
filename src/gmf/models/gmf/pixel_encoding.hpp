// SPDX-License-Identifier: MIT
// A positional encoding of each correspondence's pixels for Fusion-2's queries (issue 4 item 6b,
// beyond the paper). Fusion-2's queries know where a correspondence is in 3-D only through F_p;
// which image region it should read is left to content matching. With intrinsics the pixel is
// known, so each query gets, per view: a visibility flag v and v·sin(2^f π g), v·cos(2^f π g)
// for f = 0..F−1 and each normalised coordinate g (models/pixel_projection.hpp), i.e.
// 2·(1 + 4F) numbers (34 at F = 4). Each Fusion-2 maps them through its own Linear(P, C_q)
// (`pixel_pe`) and adds the result to the normalised queries of its attention only
// (FusionLayerImpl::forward), as DETR adds positions to queries: the encoding says where to look
// and is not written into F_p's residual stream, so the features the classifier and the next
// blocks see stay features.
#pragma once

#include <torch/torch.h>

#include <cstdint>

namespace gmf::models {

// Width of the encoding of two views at `frequencies` octaves.
int64_t pixel_encoding_dim(int64_t frequencies);

// src_grid, tgt_grid [B, N, 2] -> [B, N, pixel_encoding_dim(frequencies)] float32.
torch::Tensor pixel_encoding(const torch::Tensor& src_grid, const torch::Tensor& tgt_grid,
                             int64_t frequencies = 4);

}  // namespace gmf::models
