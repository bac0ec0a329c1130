// SPDX-License-Identifier: MIT
#include "gmf/geometry/descriptor_scan.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "gmf/core/error.hpp"
#include "gmf/core/rng.hpp"
#include "gmf/geometry/fpfh.hpp"
#include "gmf/geometry/kdtree.hpp"
#include "test_data.hpp"

namespace gmf::geometry {
namespace {

Descriptors random_descriptors(std::uint64_t seed, Eigen::Index n, Eigen::Index d) {
    Rng rng(seed);
    Descriptors f(n, d);
    for (Eigen::Index i = 0; i < n; ++i)
        for (Eigen::Index j = 0; j < d; ++j) f(i, j) = float(rng.uniform(0, 100));
    return f;
}

// Every query: the same row and bit-identical squared distance as the k-d tree (whose distances
// are nanoflann's), and the lowest row wherever rows lie at exactly that distance.
void expect_same_as_tree(const Descriptors& refs, const Descriptors& queries) {
    const FeatureKDTree tree(refs);
    const DescriptorScan scan(refs);
    std::vector<float> d2;
    const std::vector<std::int64_t> nn = scan.nearest(queries, &d2);
    ASSERT_EQ(nn.size(), std::size_t(queries.rows()));
    int differ = 0;
    for (Eigen::Index i = 0; i < queries.rows(); ++i) {
        float tree_d2 = 0;
        const std::int64_t t = tree.nearest(queries.row(i).data(), &tree_d2);
        std::uint32_t a = 0, b = 0;
        std::memcpy(&a, &d2[std::size_t(i)], 4);
        std::memcpy(&b, &tree_d2, 4);
        EXPECT_EQ(a, b) << "query " << i << ": " << d2[std::size_t(i)] << " vs " << tree_d2;
        if (nn[std::size_t(i)] != t) {
            ++differ;
            // Only a tie may differ, and then the scan has the lower row.
            const float other = (queries.row(i) - refs.row(t)).squaredNorm();
            EXPECT_LT(nn[std::size_t(i)], t) << "query " << i;
            EXPECT_NEAR(other, tree_d2, 1e-3f * (1 + tree_d2)) << "query " << i;
        }
    }
    EXPECT_LE(differ, queries.rows() / 100) << "rows at equal distance should be rare here";
}

TEST(DescriptorScan, SameRowsAndBitsAsTheKdTreeOnRandomDescriptors) {
    // Dimensions below, at and above a multiple of four; row counts not multiples of 16.
    for (const Eigen::Index d : {1, 3, 4, 5, 33, 35}) {
        SCOPED_TRACE(d);
        expect_same_as_tree(random_descriptors(1 + d, 1001, d), random_descriptors(2 + d, 203, d));
    }
}

TEST(DescriptorScan, SameAsTheKdTreeOnRealFpfh) {
    const auto dir = test::real_pair06_dir();
    GMF_REQUIRE_DATA(dir);
    const test::RealPair06 pair = test::load_real_pair06();
    const Keypoints src = fpfh_keypoints(pair.src);
    const Keypoints tgt = fpfh_keypoints(pair.tgt);
    ASSERT_GT(src.features.rows(), 1000);
    expect_same_as_tree(tgt.features, src.features);
    expect_same_as_tree(src.features, tgt.features);
}

TEST(DescriptorScan, TiesGoToTheLowestRow) {
    Descriptors refs = random_descriptors(7, 100, 33);
    refs.row(70) = refs.row(9);
    refs.row(40) = refs.row(9);
    Descriptors q = refs.row(9);
    q(0, 0) += 0.5f;  // the three copies are at the same distance, nearer than anything else
    const DescriptorScan scan(refs);
    EXPECT_EQ(scan.nearest(q)[0], 9);
    refs.row(9) = random_descriptors(8, 1, 33);
    EXPECT_EQ(DescriptorScan(refs).nearest(q)[0], 40);
}

TEST(DescriptorScan, OnlyFlagsAndEmptySides) {
    const Descriptors refs = random_descriptors(3, 50, 33);
    const Descriptors q = random_descriptors(4, 9, 33);
    const DescriptorScan scan(refs);
    const std::vector<std::int64_t> all = scan.nearest(q);
    std::vector<std::uint8_t> only(9, 0);
    only[2] = only[7] = 1;
    std::vector<float> d2;
    const std::vector<std::int64_t> some = scan.nearest(q, &d2, &only);
    for (std::size_t i = 0; i < 9; ++i) {
        EXPECT_EQ(some[i], only[i] ? all[i] : -1) << i;
        EXPECT_EQ(std::isinf(d2[i]), !only[i]) << i;
    }
    const DescriptorScan empty(Descriptors(0, 33));
    EXPECT_EQ(empty.nearest(q, &d2), std::vector<std::int64_t>(9, -1));
    EXPECT_TRUE(std::isinf(d2[0]));
    EXPECT_TRUE(scan.nearest(Descriptors(0, 33)).empty());
}

TEST(DescriptorScan, BadInput) {
    Descriptors refs = random_descriptors(5, 20, 33);
    const DescriptorScan scan(refs);
    EXPECT_THROW(scan.nearest(random_descriptors(6, 3, 32)), InvalidArgument);
    Descriptors q = random_descriptors(6, 3, 33);
    q(1, 4) = std::numeric_limits<float>::quiet_NaN();
    EXPECT_THROW(scan.nearest(q), InvalidArgument);
    const std::vector<std::uint8_t> only(2, 1);
    EXPECT_THROW(scan.nearest(random_descriptors(6, 3, 33), nullptr, &only), InvalidArgument);
    refs(3, 3) = std::numeric_limits<float>::infinity();
    EXPECT_THROW(DescriptorScan{refs}, InvalidArgument);
}

}  // namespace
}  // namespace gmf::geometry
