// SPDX-License-Identifier: MIT
#include "gmf/correspondence/sampling.hpp"

#include <algorithm>
#include <numeric>
#include <utility>

namespace gmf::correspondence {

std::vector<std::size_t> sample_indices(std::size_t size, std::size_t n, Rng& rng) {
    std::vector<std::size_t> idx(size);
    std::iota(idx.begin(), idx.end(), std::size_t(0));
    if (n >= size) return idx;
    // Partial Fisher-Yates: the first n slots become a uniform n-subset.
    for (std::size_t i = 0; i < n; ++i) {
        const std::size_t j = i + std::size_t(rng.index(size - i));
        std::swap(idx[i], idx[j]);
    }
    idx.resize(n);
    std::sort(idx.begin(), idx.end());
    return idx;
}

Correspondences sample_correspondences(const Correspondences& c, std::size_t n, Rng& rng) {
    if (n >= c.size()) return c;
    return select(c, sample_indices(c.size(), n, rng));
}

}  // namespace gmf::correspondence
