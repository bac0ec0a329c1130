// SPDX-License-Identifier: MIT
#include "gmf/correspondence/matching.hpp"

#include <gtest/gtest.h>

#include "gmf/core/error.hpp"
#include "gmf/core/rng.hpp"

namespace gmf::correspondence {
namespace {

geometry::Keypoints random_keypoints(std::uint64_t seed, int n, int dim) {
    Rng rng(seed);
    geometry::Keypoints k;
    k.features.resize(n, dim);
    for (int i = 0; i < n; ++i) {
        k.cloud.points.push_back({rng.uniform(), rng.uniform(), rng.uniform()});
        for (int d = 0; d < dim; ++d) k.features(i, d) = float(rng.uniform());
    }
    return k;
}

TEST(MatchDescriptors, RecoversAPermutation) {
    const geometry::Keypoints src = random_keypoints(1, 500, 33);
    // The target holds the same descriptors (slightly perturbed) in a shuffled order.
    Rng rng(2);
    std::vector<std::int64_t> perm(500);
    for (int i = 0; i < 500; ++i) perm[std::size_t(i)] = i;
    for (std::size_t i = 499; i > 0; --i) std::swap(perm[i], perm[rng.index(i + 1)]);
    geometry::Keypoints tgt;
    tgt.features.resize(500, 33);
    tgt.cloud.points.resize(500);
    for (int i = 0; i < 500; ++i) {
        const auto j = perm[std::size_t(i)];
        tgt.features.row(j) = src.features.row(i).array() + 1e-4f * float(rng.uniform());
        tgt.cloud.points[std::size_t(j)] = src.cloud.points[std::size_t(i)] * 2.0;
    }
    const Correspondences c = match_descriptors(src, tgt);
    ASSERT_EQ(c.size(), 500u);
    for (std::size_t i = 0; i < 500; ++i) {
        EXPECT_EQ(c.src_index[i], std::int64_t(i));
        EXPECT_EQ(c.tgt_index[i], perm[i]);
        EXPECT_TRUE(c.tgt[i].isApprox(c.src[i] * 2.0));
    }
    const Correspondences m = match_descriptors(src, tgt, {true});
    EXPECT_EQ(m.size(), 500u);
}

TEST(MatchDescriptors, MutualDropsOneSidedPairs) {
    // 1-d descriptors: src {0, 0.1, 5}, tgt {0.04, 4}. Forward NN: 0->0, 0.1->0, 5->1.
    // Backward: 0.04 -> src 0 and 4 -> src 2, so src 1's pair is one-sided.
    geometry::Keypoints src, tgt;
    src.features.resize(3, 1);
    src.features << 0.0f, 0.1f, 5.0f;
    src.cloud.points = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
    tgt.features.resize(2, 1);
    tgt.features << 0.04f, 4.0f;
    tgt.cloud.points = {{0, 1, 0}, {0, 2, 0}};
    const Correspondences all = match_descriptors(src, tgt);
    ASSERT_EQ(all.size(), 3u);
    EXPECT_EQ(all.tgt_index, (std::vector<std::int64_t>{0, 0, 1}));
    const Correspondences mutual = match_descriptors(src, tgt, {true});
    ASSERT_EQ(mutual.size(), 2u);
    EXPECT_EQ(mutual.src_index, (std::vector<std::int64_t>{0, 2}));
    EXPECT_EQ(mutual.tgt_index, (std::vector<std::int64_t>{0, 1}));
    EXPECT_TRUE(mutual.tgt[1].isApprox(Eigen::Vector3d(0, 2, 0)));
}

TEST(MatchDescriptors, BadInput) {
    const geometry::Keypoints a = random_keypoints(3, 10, 33), b = random_keypoints(4, 10, 16);
    EXPECT_THROW(match_descriptors(a, b), InvalidArgument);
    geometry::Keypoints empty;
    EXPECT_THROW(match_descriptors(a, empty), InvalidArgument);
    geometry::Keypoints short_rows = random_keypoints(5, 10, 33);
    short_rows.cloud.points.pop_back();
    EXPECT_THROW(match_descriptors(short_rows, a), InvalidArgument);
    geometry::Keypoints nan = random_keypoints(6, 10, 33);
    nan.features(3, 3) = std::nanf("");
    EXPECT_THROW(match_descriptors(nan, a), InvalidArgument);
}

}  // namespace
}  // namespace gmf::correspondence
