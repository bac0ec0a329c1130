// SPDX-License-Identifier: MIT
// Labelled correspondence sets on the parity fixture's recipe, for the tests of β and what reads
// it: sources in a 3 m cube, a random rigid motion, a share `inliers` of the targets the moved
// sources with 1 cm noise, the rest uniform in the moved cube (~8 % β > 0 at 10 % inliers). The
// inlier ratios and extents of 3DMatch-like sets.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <tuple>

#include "gmf/models/backbone.hpp"

namespace gmf::models::test_sets {

struct CubeCorrespondences {
    torch::Tensor src, tgt, labels;  // [B, n, 3], [B, n, 3], [B, n] float 0/1
};

inline CubeCorrespondences cube_correspondences(int64_t batch, int64_t n, double inliers,
                                                uint64_t seed) {
    torch::manual_seed(seed);
    const torch::Tensor src = torch::rand({batch, n, 3}) * 3;
    const torch::Tensor R = std::get<0>(torch::linalg::qr(torch::randn({3, 3})));
    const torch::Tensor t = torch::rand({3}) * 2 - 1;
    torch::Tensor tgt = (torch::rand({batch, n, 3}) * 3).matmul(R.t()) + t;
    const torch::Tensor inlier = torch::rand({batch, n}) < inliers;
    const torch::Tensor moved = src.matmul(R.t()) + t + 0.01 * torch::randn({batch, n, 3});
    tgt = torch::where(inlier.unsqueeze(-1), moved, tgt);
    return {src, tgt, inlier.to(torch::kFloat32)};
}

// B sets of n correspondences, all inliers of one translation: sources in a 2 m cube, targets
// their copy shifted by 0.3 m with 1 cm noise.
inline BackboneInput shifted_copy_input(int64_t b, int64_t n, uint64_t seed) {
    torch::manual_seed(seed);
    const torch::Tensor src = torch::rand({b, n, 3}) * 2;
    return BackboneInput::from_points(src, src + 0.3 + 0.01 * torch::randn({b, n, 3}));
}

}  // namespace gmf::models::test_sets
