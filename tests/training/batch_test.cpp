// SPDX-License-Identifier: MIT
#include "gmf/training/batch.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <set>

#include "gmf/models/nn/geometry.hpp"

#include "training_fixtures.hpp"

namespace gmf::training {
namespace {

TEST(Batch, SamplingIsAscendingAndFillsSmallSets) {
    Rng rng(1);
    const auto a = sample_with_fill(100, 30, rng);
    ASSERT_EQ(a.size(), 30u);
    EXPECT_TRUE(std::is_sorted(a.begin(), a.end()));
    EXPECT_EQ(std::set<size_t>(a.begin(), a.end()).size(), 30u);  // distinct
    const auto b = sample_with_fill(10, 25, rng);
    ASSERT_EQ(b.size(), 25u);
    EXPECT_TRUE(std::is_sorted(b.begin(), b.end()));
    EXPECT_EQ(std::set<size_t>(b.begin(), b.end()).size(), 10u);  // every index, some twice
}

TEST(Batch, ShapesLabelsAndCentring) {
    const auto pairs = fixtures::synthetic_pairs(3, 80, 0.4, 3);
    const std::vector<const PairSample*> ptrs = {&pairs[0], &pairs[1], &pairs[2]};
    Rng rng(4);
    const TrainingBatch batch = make_batch(ptrs, 50, AugmentOptions(), 0.10, rng);
    EXPECT_EQ(batch.input.corr.sizes(), (std::vector<int64_t>{3, 50, 6}));
    EXPECT_EQ(batch.labels.sizes(), (std::vector<int64_t>{3, 50}));
    EXPECT_EQ(batch.T_gt.sizes(), (std::vector<int64_t>{3, 4, 4}));
    EXPECT_LT(batch.input.corr.mean(1).abs().max().item<double>(), 1e-5);
    // Labels are the residual test under the augmented ground truth.
    const torch::Tensor res =
        (models::transform_points(batch.T_gt, batch.input.src) - batch.input.tgt).norm(2, -1);
    const torch::Tensor agree = (res < 0.10).to(torch::kFloat32) == batch.labels;
    EXPECT_GE(agree.to(torch::kFloat32).mean().item<double>(), 0.99);  // float32 at the edge
    // About 40% inliers (2 mm noise plus ≤ 5 mm augmentation noise keeps them within τ).
    EXPECT_GT(batch.labels.mean().item<double>(), 0.25);
    EXPECT_LT(batch.labels.mean().item<double>(), 0.6);

    Rng again(4);
    const TrainingBatch same = make_batch(ptrs, 50, AugmentOptions(), 0.10, again);
    EXPECT_TRUE(torch::equal(batch.input.corr, same.input.corr));
    EXPECT_TRUE(torch::equal(batch.labels, same.labels));
}

}  // namespace
}  // namespace gmf::training
