// SPDX-License-Identifier: MIT
// Random subsets of correspondences (spec §5: 1000 per pair in training), drawn from gmf::Rng so a
// seed gives the same subset on every platform.
#pragma once

#include <cstddef>
#include <vector>

#include "gmf/core/correspondences.hpp"
#include "gmf/core/rng.hpp"

namespace gmf::correspondence {

// n distinct indices out of [0, size), uniformly, returned in ascending order; all of them when
// n >= size. Ascending order keeps the input's order meaningful after sampling (LCPE convolves
// along correspondence order, spec §3).
std::vector<std::size_t> sample_indices(std::size_t size, std::size_t n, Rng& rng);

// select(c, sample_indices(c.size(), n, rng)): without replacement, c itself when n >= c.size().
Correspondences sample_correspondences(const Correspondences& c, std::size_t n, Rng& rng);

}  // namespace gmf::correspondence
