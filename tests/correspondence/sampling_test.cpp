// SPDX-License-Identifier: MIT
#include "gmf/correspondence/sampling.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <set>

namespace gmf::correspondence {
namespace {

TEST(SampleIndices, DistinctSortedAndUniform) {
    Rng rng(1);
    std::vector<int> hits(100, 0);
    for (int trial = 0; trial < 4000; ++trial) {
        const auto idx = sample_indices(100, 10, rng);
        ASSERT_EQ(idx.size(), 10u);
        EXPECT_TRUE(std::is_sorted(idx.begin(), idx.end()));
        EXPECT_EQ(std::set<std::size_t>(idx.begin(), idx.end()).size(), 10u);
        for (auto i : idx) {
            ASSERT_LT(i, 100u);
            ++hits[i];
        }
    }
    // Each index is expected 400 times (sd ~19); 6 sd bounds.
    for (int h : hits) {
        EXPECT_GT(h, 285);
        EXPECT_LT(h, 515);
    }
}

TEST(SampleIndices, AllWhenNIsLargeAndSeeded) {
    Rng rng(2);
    EXPECT_EQ(sample_indices(5, 5, rng), (std::vector<std::size_t>{0, 1, 2, 3, 4}));
    EXPECT_EQ(sample_indices(5, 50, rng).size(), 5u);
    EXPECT_TRUE(sample_indices(0, 3, rng).empty());
    EXPECT_TRUE(sample_indices(10, 0, rng).empty());
    Rng a(7), b(7);
    EXPECT_EQ(sample_indices(1000, 100, a), sample_indices(1000, 100, b));
}

TEST(SampleCorrespondences, KeepsPairsTogether) {
    Correspondences c;
    for (int i = 0; i < 50; ++i) {
        c.src.push_back({double(i), 0, 0});
        c.tgt.push_back({0, double(i), 0});
        c.src_index.push_back(i);
        c.tgt_index.push_back(100 + i);
    }
    Rng rng(3);
    const Correspondences s = sample_correspondences(c, 20, rng);
    ASSERT_EQ(s.size(), 20u);
    for (std::size_t k = 0; k < s.size(); ++k) {
        EXPECT_EQ(s.src[k].x(), s.tgt[k].y());
        EXPECT_EQ(s.tgt_index[k], 100 + s.src_index[k]);
        if (k > 0) EXPECT_LT(s.src_index[k - 1], s.src_index[k]);
    }
    EXPECT_EQ(sample_correspondences(c, 50, rng).size(), 50u);
}

}  // namespace
}  // namespace gmf::correspondence
