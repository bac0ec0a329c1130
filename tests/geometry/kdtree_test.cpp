// SPDX-License-Identifier: MIT
#include "gmf/geometry/kdtree.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "gmf/core/error.hpp"
#include "estimators/test_scene.hpp"
#include "gmf/core/rng.hpp"

namespace gmf::geometry {
namespace {

std::vector<Eigen::Vector3d> random_points(std::uint64_t seed, std::size_t n) {
    return test::uniform_points(seed, n, Eigen::Vector3d::Constant(-1), Eigen::Vector3d::Constant(1));
}

// Brute-force k nearest, ties by index (continuous random data has none).
std::vector<std::int64_t> brute_knn(const std::vector<Eigen::Vector3d>& pts,
                                    const Eigen::Vector3d& q, std::size_t k) {
    std::vector<std::int64_t> idx(pts.size());
    std::iota(idx.begin(), idx.end(), 0);
    std::sort(idx.begin(), idx.end(), [&](std::int64_t a, std::int64_t b) {
        return (pts[a] - q).squaredNorm() < (pts[b] - q).squaredNorm();
    });
    idx.resize(std::min(k, idx.size()));
    return idx;
}

TEST(KDTree3, KnnMatchesBruteForce) {
    const auto pts = random_points(1, 2000);
    const KDTree3 tree(pts);
    EXPECT_EQ(tree.size(), 2000u);
    Rng rng(2);
    for (int trial = 0; trial < 50; ++trial) {
        const Eigen::Vector3d q(rng.uniform(-1.2, 1.2), rng.uniform(-1.2, 1.2),
                                rng.uniform(-1.2, 1.2));
        std::vector<std::int64_t> idx;
        std::vector<double> d2;
        tree.knn(q, 7, &idx, &d2);
        ASSERT_EQ(idx, brute_knn(pts, q, 7));
        for (std::size_t i = 0; i < idx.size(); ++i) {
            EXPECT_NEAR(d2[i], (pts[std::size_t(idx[i])] - q).squaredNorm(), 1e-15);
            if (i > 0) EXPECT_LE(d2[i - 1], d2[i]);
        }
        double nd2 = -1;
        EXPECT_EQ(tree.nearest(q, &nd2), idx[0]);
        EXPECT_DOUBLE_EQ(nd2, d2[0]);
    }
}

TEST(KDTree3, RadiusMatchesBruteForce) {
    const auto pts = random_points(3, 3000);
    const KDTree3 tree(pts);
    Rng rng(4);
    for (int trial = 0; trial < 30; ++trial) {
        const Eigen::Vector3d q(rng.uniform(-1, 1), rng.uniform(-1, 1), rng.uniform(-1, 1));
        const double r = 0.25;
        std::vector<std::int64_t> idx;
        std::vector<double> d2;
        tree.radius(q, r, &idx, &d2);
        std::vector<std::int64_t> expect;
        for (std::size_t i = 0; i < pts.size(); ++i) {
            if ((pts[i] - q).norm() <= r) expect.push_back(std::int64_t(i));
        }
        ASSERT_EQ(idx.size(), expect.size());
        EXPECT_TRUE(std::is_sorted(d2.begin(), d2.end()));
        std::sort(idx.begin(), idx.end());
        EXPECT_EQ(idx, expect);
    }
}

TEST(KDTree3, HybridIsTheNearestWithinTheRadius) {
    const auto pts = random_points(6, 3000);
    const KDTree3 tree(pts);
    Rng rng(7);
    std::vector<std::uint32_t> idx(500, 7);  // stale content and capacity must not leak through
    std::vector<double> d2;
    std::size_t full = 0, partial = 0;
    for (int trial = 0; trial < 60; ++trial) {
        const Eigen::Vector3d q(rng.uniform(-1.1, 1.1), rng.uniform(-1.1, 1.1),
                                rng.uniform(-1.1, 1.1));
        const double r = rng.uniform(0.05, 0.3);
        const int max_nn = 1 + int(rng.index(40));
        const std::size_t found = tree.hybrid(q, r, max_nn, &idx, &d2);
        // Expected: the brute-force nearest, cut at max_nn and at distance < r.
        std::vector<std::int64_t> expect = brute_knn(pts, q, std::size_t(max_nn));
        while (!expect.empty() && !((pts[std::size_t(expect.back())] - q).norm() < r)) {
            expect.pop_back();
        }
        ASSERT_EQ(found, expect.size());
        ASSERT_EQ(idx.size(), found);
        ASSERT_EQ(d2.size(), found);
        for (std::size_t i = 0; i < found; ++i) {
            EXPECT_EQ(std::int64_t(idx[i]), expect[i]);
            EXPECT_NEAR(d2[i], (pts[idx[i]] - q).squaredNorm(), 1e-15);
        }
        (found == std::size_t(max_nn) ? full : partial) += 1;
    }
    // Both limits were exercised: some queries hit max_nn, others ran out of radius.
    EXPECT_GT(full, 5u);
    EXPECT_GT(partial, 5u);
    EXPECT_THROW(tree.hybrid({0, 0, 0}, 0.1, 0, &idx, &d2), InvalidArgument);
    EXPECT_THROW(tree.hybrid({0, 0, 0}, -0.1, 3, &idx, &d2), InvalidArgument);
    EXPECT_THROW(tree.hybrid({0, 0, 0}, std::nan(""), 3, &idx, &d2), InvalidArgument);
    const std::vector<Eigen::Vector3d> none;
    EXPECT_EQ(KDTree3(none).hybrid({0, 0, 0}, 1.0, 5, &idx, &d2), 0u);
    EXPECT_TRUE(idx.empty());
}

TEST(KDTree3, KLargerThanSizeAndEmptyTree) {
    const std::vector<Eigen::Vector3d> three = {{0, 0, 0}, {1, 0, 0}, {0, 2, 0}};
    const KDTree3 tree(three);
    std::vector<std::int64_t> idx;
    std::vector<double> d2;
    tree.knn({0.1, 0, 0}, 10, &idx, &d2);
    EXPECT_EQ(idx, (std::vector<std::int64_t>{0, 1, 2}));
    EXPECT_THROW(tree.knn({0, 0, 0}, 0, &idx, &d2), InvalidArgument);
    EXPECT_THROW(tree.radius({0, 0, 0}, -1.0, &idx, &d2), InvalidArgument);

    const std::vector<Eigen::Vector3d> none;
    const KDTree3 empty(none);
    double nd2 = 0;
    EXPECT_EQ(empty.nearest({0, 0, 0}, &nd2), -1);
    EXPECT_TRUE(std::isinf(nd2));
    empty.knn({0, 0, 0}, 3, &idx, &d2);
    EXPECT_TRUE(idx.empty());
    empty.radius({0, 0, 0}, 1.0, &idx, &d2);
    EXPECT_TRUE(idx.empty());
}

TEST(FeatureKDTree, NearestAndKnnMatchBruteForce) {
    Rng rng(5);
    const int n = 1500, dim = 33;
    Descriptors f(n, dim);
    for (int i = 0; i < n; ++i) {
        for (int d = 0; d < dim; ++d) f(i, d) = float(rng.uniform());
    }
    const FeatureKDTree tree(f);
    EXPECT_EQ(tree.size(), std::size_t(n));
    EXPECT_EQ(tree.dim(), dim);
    for (int trial = 0; trial < 40; ++trial) {
        Eigen::Matrix<float, 1, Eigen::Dynamic> q(dim);
        for (int d = 0; d < dim; ++d) q(d) = float(rng.uniform());
        std::vector<std::pair<float, std::int64_t>> all;
        for (int i = 0; i < n; ++i) all.push_back({(f.row(i) - q).squaredNorm(), i});
        std::sort(all.begin(), all.end());
        float d2 = -1;
        EXPECT_EQ(tree.nearest(q.data(), &d2), all[0].second);
        EXPECT_NEAR(d2, all[0].first, 1e-4f);
        std::vector<std::int64_t> idx;
        std::vector<float> dk;
        tree.knn(q.data(), 5, &idx, &dk);
        ASSERT_EQ(idx.size(), 5u);
        for (int k = 0; k < 5; ++k) EXPECT_EQ(idx[std::size_t(k)], all[std::size_t(k)].second);
    }
}

TEST(FeatureKDTree, CopiesItsInputAndRejectsNaN) {
    Descriptors f = Descriptors::Zero(3, 2);
    f(1, 0) = 1.0f;
    f(2, 1) = 1.0f;
    const FeatureKDTree tree(f);
    f.setConstant(100.0f);  // the tree keeps its own copy
    const float q[2] = {0.9f, 0.1f};
    EXPECT_EQ(tree.nearest(q), 1);
    Descriptors bad = Descriptors::Zero(2, 2);
    bad(1, 1) = std::nanf("");
    EXPECT_THROW(FeatureKDTree{bad}, InvalidArgument);
}

}  // namespace
}  // namespace gmf::geometry
