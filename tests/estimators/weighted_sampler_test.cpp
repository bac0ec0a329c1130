// SPDX-License-Identifier: MIT
// guided_ransac's draws: frequencies follow the weights, triples are distinct, a seed repeats.
#include "gmf/estimators/weighted_sampler.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <set>

namespace gmf::estimators {
namespace {

// Pearson's chi-square of observed counts against expected ones.
double chi_square(const std::vector<double>& observed, const std::vector<double>& expected) {
    double x = 0.0;
    for (std::size_t i = 0; i < observed.size(); ++i) {
        if (expected[i] > 0.0) x += (observed[i] - expected[i]) * (observed[i] - expected[i]) /
                                    expected[i];
    }
    return x;
}

TEST(WeightedSampler, DrawsFollowTheWeights) {
    // Weights 0, 1, 2, ..., 9 (index 0 never drawn) and a large one.
    std::vector<double> w;
    for (int i = 0; i < 10; ++i) w.push_back(double(i));
    w.push_back(30.0);
    const WeightedSampler s(w);
    ASSERT_TRUE(s.usable());
    EXPECT_DOUBLE_EQ(s.total(), 75.0);
    Rng rng(5);
    const int draws = 200000;
    std::vector<double> count(w.size(), 0.0), expected(w.size());
    for (int k = 0; k < draws; ++k) count[s.draw(rng)] += 1.0;
    for (std::size_t i = 0; i < w.size(); ++i) expected[i] = draws * w[i] / 75.0;
    EXPECT_EQ(count[0], 0.0);
    // 9 degrees of freedom (index 0 has none): P(chi2 > 27.9) = 0.001.
    EXPECT_LT(chi_square(count, expected), 27.9);
    EXPECT_NEAR(count[10] / draws, 0.4, 0.005);
}

TEST(WeightedSampler, TriplesAreDistinctAndFollowTheWeightsLeft) {
    // One heavy entry of four: it is the first element of a triple 70% of the time, and the
    // second is drawn from the rest in proportion to their weights.
    const std::vector<double> w = {7.0, 1.0, 1.0, 1.0};
    const WeightedSampler s(w);
    Rng rng(11);
    const int draws = 100000;
    std::vector<double> first(4, 0.0), second_after_0(4, 0.0);
    int after_0 = 0;
    for (int k = 0; k < draws; ++k) {
        std::array<std::uint32_t, 3> t{};
        ASSERT_TRUE(s.triple(rng, &t));
        ASSERT_EQ(std::set<std::uint32_t>(t.begin(), t.end()).size(), 3u);
        first[t[0]] += 1.0;
        if (t[0] == 0) {
            ++after_0;
            second_after_0[t[1]] += 1.0;
        }
    }
    EXPECT_NEAR(first[0] / draws, 0.7, 0.006);
    EXPECT_EQ(second_after_0[0], 0.0);
    for (int i = 1; i < 4; ++i) EXPECT_NEAR(second_after_0[i] / after_0, 1.0 / 3.0, 0.01);
}

TEST(WeightedSampler, SeededAndBounded) {
    std::vector<double> w(1000);
    for (std::size_t i = 0; i < w.size(); ++i) w[i] = double((i * 37) % 11);
    const WeightedSampler s(w);
    Rng a(3), b(3);
    for (int k = 0; k < 1000; ++k) ASSERT_EQ(s.draw(a), s.draw(b));
    // Fewer than 3 positive weights: no distinct triple exists.
    EXPECT_FALSE(WeightedSampler({0.0, 1.0, 0.0, 2.0}).usable());
    // Almost all weight on one entry: redraws run out and triple() says so instead of looping.
    const WeightedSampler spike({1e30, 1.0, 1.0});
    Rng r(1);
    std::array<std::uint32_t, 3> t{};
    EXPECT_FALSE(spike.triple(r, &t));
}

}  // namespace
}  // namespace gmf::estimators
