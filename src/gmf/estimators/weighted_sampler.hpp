// SPDX-License-Identifier: MIT
// Index draws in proportion to weights, for guided_ransac's samples: a prefix-sum table and a
// binary search per draw (O(log N)), from a gmf::Rng, so a seed gives the same indices on every
// platform.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "gmf/core/rng.hpp"

namespace gmf::estimators {

class WeightedSampler {
   public:
    // A redraw that keeps hitting the indices already taken means the weight sits on one or two
    // entries; after this many tries triple() gives up rather than loop.
    static constexpr int kMaxRedraws = 64;

    // Weights finite and >= 0 (the caller checks; guided_ransac names a bad one).
    explicit WeightedSampler(const std::vector<double>& weights);

    // At least 3 positive weights: a distinct triple can be drawn.
    bool usable() const { return positive_ >= 3; }
    double total() const { return total_; }
    std::size_t size() const { return cdf_.size(); }

    // Index i with probability weights[i] / total(); needs total() > 0.
    std::uint64_t draw(Rng& rng) const;

    // Three distinct indices, each drawn in proportion to its weight among those not yet taken
    // (sequential draws, duplicates redrawn); false when kMaxRedraws redraws did not help.
    bool triple(Rng& rng, std::array<std::uint32_t, 3>* out) const;

   private:
    std::vector<double> cdf_;  // cdf_[i] = weights[0] + ... + weights[i]
    double total_ = 0.0;
    std::size_t positive_ = 0;
    std::uint64_t last_positive_ = 0;
};

}  // namespace gmf::estimators
