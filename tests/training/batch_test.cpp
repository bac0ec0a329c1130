// SPDX-License-Identifier: MIT
#include "gmf/training/batch.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <set>

#include "gmf/core/error.hpp"
#include "gmf/correspondence/labels.hpp"
#include "gmf/models/nn/geometry.hpp"

#include "training/training_fixtures.hpp"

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

TEST(Batch, InlierFloorRaisesTheRatioOnlyWhereNeeded) {
    // 5% inliers (≈ 100 of 2000): the floor of 30% lifts each set to 30% of 200 = 60 inliers.
    const auto low = fixtures::synthetic_pairs(2, 2000, 0.05, 7);
    const std::vector<const PairSample*> ptrs = {&low[0], &low[1]};
    Rng rng(9);
    const TrainingBatch plain = make_batch(ptrs, 200, AugmentOptions(), 0.10, rng);
    EXPECT_LT(plain.labels.mean().item<double>(), 0.12);
    Rng rng2(9);
    const TrainingBatch lifted =
        make_batch(ptrs, 200, AugmentOptions(), 0.10, rng2, nullptr, 0.30);
    for (int64_t k = 0; k < 2; ++k) {
        const double ratio = lifted.labels[k].mean().item<double>();
        EXPECT_GE(ratio, 0.29) << "set " << k;  // ≥ 60 of 200 (augmentation noise ≤ 5 mm)
        EXPECT_LE(ratio, 0.31) << "set " << k;
    }
    // Indices: ascending, distinct inliers, and all of a pair's inliers when it has fewer.
    Rng rng3(2);
    const auto idx = sample_with_inlier_floor(low[0], 200, 0.30, 0.10, rng3);
    ASSERT_EQ(idx.size(), 200u);
    EXPECT_TRUE(std::is_sorted(idx.begin(), idx.end()));
    Rng rng4(2);
    const auto few = sample_with_inlier_floor(low[0], 200, 0.90, 0.10, rng4);
    const auto labels = correspondence::inlier_labels(low[0].correspondences, low[0].T_gt, 0.10);
    std::size_t total = 0, taken = 0;
    for (std::uint8_t l : labels) total += l;
    for (std::size_t i : few) taken += labels[i];
    EXPECT_GT(total, 50u);
    EXPECT_LT(total, 180u);
    EXPECT_EQ(taken, total);  // fewer than the 180 wanted: every inlier once
    // A pair already above the floor is sampled as without it (the same draws).
    const auto high = fixtures::synthetic_pairs(1, 300, 0.5, 3);
    Rng a(5), b(5);
    EXPECT_EQ(sample_with_inlier_floor(high[0], 100, 0.30, 0.10, a),
              sample_with_fill(high[0].correspondences.size(), 100, b));
    Rng c(5);
    EXPECT_THROW(sample_with_inlier_floor(high[0], 100, 1.0, 0.10, c), InvalidArgument);
}

}  // namespace
}  // namespace gmf::training
