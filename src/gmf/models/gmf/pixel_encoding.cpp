// SPDX-License-Identifier: MIT
#include "gmf/models/gmf/pixel_encoding.hpp"

#include <cmath>
#include <vector>

#include "gmf/core/error.hpp"
#include "gmf/models/pixel_projection.hpp"

namespace gmf::models {

namespace {

torch::Tensor pixel_encoding_view(const torch::Tensor& grid, int64_t frequencies) {
    const torch::Tensor visible = pixel_visible(grid).unsqueeze(-1).to(torch::kFloat32);
    std::vector<torch::Tensor> parts = {visible};
    const torch::Tensor g = grid.to(torch::kFloat32);
    for (int64_t f = 0; f < frequencies; ++f) {
        const torch::Tensor a = g * static_cast<float>(std::ldexp(M_PI, static_cast<int>(f)));
        parts.push_back(torch::sin(a) * visible);
        parts.push_back(torch::cos(a) * visible);
    }
    return torch::cat(parts, -1);
}

}  // namespace

int64_t pixel_encoding_dim(int64_t frequencies) { return 2 * (1 + 4 * frequencies); }

torch::Tensor pixel_encoding(const torch::Tensor& src_grid, const torch::Tensor& tgt_grid,
                             int64_t frequencies) {
    if (frequencies <= 0 || frequencies > 16) {
        throw InvalidArgument("pixel_encoding: frequencies = " + std::to_string(frequencies) +
                              ": must be in [1, 16]");
    }
    for (const auto* g : {&src_grid, &tgt_grid}) {
        if (!g->defined() || g->dim() != 3 || g->size(2) != 2) {
            throw InvalidArgument("pixel_encoding: pixels must be [B, N, 2]");
        }
    }
    return torch::cat({pixel_encoding_view(src_grid, frequencies), pixel_encoding_view(tgt_grid, frequencies)},
                      -1);
}

}  // namespace gmf::models
