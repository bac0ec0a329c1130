// SPDX-License-Identifier: MIT
#include "gmf/estimators/weighted_sampler.hpp"

#include <algorithm>

namespace gmf::estimators {

WeightedSampler::WeightedSampler(const std::vector<double>& weights) : cdf_(weights.size()) {
    double sum = 0.0;
    for (std::size_t i = 0; i < weights.size(); ++i) {
        sum += weights[i];
        cdf_[i] = sum;
        if (weights[i] > 0.0) {
            ++positive_;
            last_positive_ = i;
        }
    }
    total_ = sum;
}

std::uint64_t WeightedSampler::draw(Rng& rng) const {
    const double u = rng.uniform() * total_;
    // The first prefix sum above u: a zero weight owns an empty interval and is never drawn.
    const auto it = std::upper_bound(cdf_.begin(), cdf_.end(), u);
    // u can round up to total_; the last positive weight owns the top of the range.
    return std::min<std::uint64_t>(std::uint64_t(it - cdf_.begin()), last_positive_);
}

bool WeightedSampler::triple(Rng& rng, std::array<std::uint32_t, 3>* out) const {
    const std::uint64_t a = draw(rng);
    std::uint64_t b = draw(rng);
    for (int k = 0; b == a; ++k) {
        if (k == kMaxRedraws) return false;
        b = draw(rng);
    }
    std::uint64_t c = draw(rng);
    for (int k = 0; c == a || c == b; ++k) {
        if (k == kMaxRedraws) return false;
        c = draw(rng);
    }
    *out = {std::uint32_t(a), std::uint32_t(b), std::uint32_t(c)};
    return true;
}

}  // namespace gmf::estimators
