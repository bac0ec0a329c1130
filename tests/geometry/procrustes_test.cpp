// SPDX-License-Identifier: MIT
#include "gmf/geometry/procrustes.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "estimators/test_scene.hpp"
#include "gmf/core/error.hpp"

namespace gmf::geometry {
namespace {

std::vector<Eigen::Vector3d> cloud(std::uint64_t seed, std::size_t n) {
    return test::uniform_points(seed, n, {-2, -2, -1}, {2, 2, 3});
}

std::vector<Eigen::Vector3d> mapped(const std::vector<Eigen::Vector3d>& p,
                                    const Eigen::Matrix4d& T) {
    std::vector<Eigen::Vector3d> q;
    for (const auto& x : p) q.push_back(apply(T, x));
    return q;
}

TEST(WeightedProcrustes, ExactRecoveryNoiseFree) {
    Rng rng(1);
    for (int trial = 0; trial < 20; ++trial) {
        const Eigen::Matrix4d T = test::random_rigid(rng, M_PI, 5.0);
        const auto src = cloud(100 + trial, 50);
        const ProcrustesResult r = weighted_procrustes(src, mapped(src, T));
        ASSERT_TRUE(r.valid) << r.reason;
        EXPECT_LT((r.T_tgt_src - T).cwiseAbs().maxCoeff(), 1e-9);
        EXPECT_TRUE(r.reason.empty());
    }
    // Three points (the RANSAC minimum) are enough.
    const Eigen::Matrix4d T = test::random_rigid(rng, 2.0, 1.0);
    const std::vector<Eigen::Vector3d> tri = {{0, 0, 0}, {1, 0, 0}, {0, 0.5, 0.2}};
    const ProcrustesResult r = weighted_procrustes(tri, mapped(tri, T));
    ASSERT_TRUE(r.valid);
    EXPECT_LT((r.T_tgt_src - T).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(WeightedProcrustes, WeightsAreHonoured) {
    Rng rng(2);
    const Eigen::Matrix4d T = test::random_rigid(rng, 1.0, 1.0);
    auto src = cloud(3, 30);
    auto tgt = mapped(src, T);
    // Ten gross outliers with zero weight change nothing.
    std::vector<double> w(src.size(), 1.0);
    for (int i = 0; i < 10; ++i) {
        src.push_back({rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-2, 2)});
        tgt.push_back({rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-2, 2)});
        w.push_back(0.0);
    }
    const ProcrustesResult r0 = weighted_procrustes(src, tgt, &w);
    ASSERT_TRUE(r0.valid);
    EXPECT_LT((r0.T_tgt_src - T).cwiseAbs().maxCoeff(), 1e-9);
    // Without the weights the outliers pull the estimate away.
    const ProcrustesResult r1 = weighted_procrustes(src, tgt);
    ASSERT_TRUE(r1.valid);
    EXPECT_GT((r1.T_tgt_src - T).cwiseAbs().maxCoeff(), 1e-3);

    // A weight of 3 equals three copies of the pair (noisy data, so the optimum is not exact).
    auto noisy = cloud(4, 12);
    auto noisy_t = mapped(noisy, T);
    for (auto& q : noisy_t) q += Eigen::Vector3d(rng.normal(), rng.normal(), rng.normal()) * 0.05;
    std::vector<double> w3(noisy.size(), 1.0);
    w3[5] = 3.0;
    auto dup = noisy, dup_t = noisy_t;
    for (int k = 0; k < 2; ++k) {
        dup.push_back(noisy[5]);
        dup_t.push_back(noisy_t[5]);
    }
    const ProcrustesResult a = weighted_procrustes(noisy, noisy_t, &w3);
    const ProcrustesResult b = weighted_procrustes(dup, dup_t);
    ASSERT_TRUE(a.valid && b.valid);
    EXPECT_LT((a.T_tgt_src - b.T_tgt_src).cwiseAbs().maxCoeff(), 1e-12);
    const ProcrustesResult unweighted = weighted_procrustes(noisy, noisy_t);
    EXPECT_GT((a.T_tgt_src - unweighted.T_tgt_src).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(WeightedProcrustes, ReflectionGivesProperRotation) {
    // The target is the mirror image of the source: the unconstrained optimum is a reflection.
    const auto src = cloud(5, 20);
    std::vector<Eigen::Vector3d> tgt;
    for (const auto& p : src) tgt.push_back({p.x(), p.y(), -p.z()});
    const ProcrustesResult r = weighted_procrustes(src, tgt);
    ASSERT_TRUE(r.valid);
    const Eigen::Matrix3d R = r.T_tgt_src.topLeftCorner<3, 3>();
    EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
    EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_TRUE(is_rigid(r.T_tgt_src, 1e-9));
}

TEST(WeightedProcrustes, DegenerateInputIsInvalidWithReason) {
    const std::vector<Eigen::Vector3d> two = {{0, 0, 0}, {1, 0, 0}};
    ProcrustesResult r = weighted_procrustes(two, two);
    EXPECT_FALSE(r.valid);
    EXPECT_NE(r.reason.find("positive weight"), std::string::npos) << r.reason;

    const std::vector<Eigen::Vector3d> line = {{0, 0, 0}, {1, 1, 1}, {2, 2, 2}, {-3, -3, -3}};
    r = weighted_procrustes(line, line);
    EXPECT_FALSE(r.valid);
    EXPECT_NE(r.reason.find("collinear"), std::string::npos) << r.reason;

    const std::vector<Eigen::Vector3d> same(5, Eigen::Vector3d(1, 2, 3));
    r = weighted_procrustes(same, cloud(6, 5));
    EXPECT_FALSE(r.valid);
    EXPECT_NE(r.reason.find("source points coincide"), std::string::npos) << r.reason;

    // Collinear only on the target side.
    const auto src = cloud(7, 4);
    r = weighted_procrustes(src, line);
    EXPECT_FALSE(r.valid);
    EXPECT_NE(r.reason.find("target points are collinear"), std::string::npos) << r.reason;

    // Five points but only two with positive weight.
    const auto five = cloud(8, 5);
    const std::vector<double> w = {1, 0, 0, 2, 0};
    r = weighted_procrustes(five, five, &w);
    EXPECT_FALSE(r.valid);
}

TEST(WeightedProcrustes, BadArgumentsThrow) {
    const auto a = cloud(9, 5), b = cloud(10, 4);
    EXPECT_THROW(weighted_procrustes(a, b), InvalidArgument);
    const auto c = cloud(11, 5);
    std::vector<double> w = {1, 1, 1, 1};
    EXPECT_THROW(weighted_procrustes(a, c, &w), InvalidArgument);
    w = {1, 1, -1, 1, 1};
    EXPECT_THROW(weighted_procrustes(a, c, &w), InvalidArgument);
    w = {1, 1, std::nan(""), 1, 1};
    EXPECT_THROW(weighted_procrustes(a, c, &w), InvalidArgument);
    auto bad = c;
    bad[2].y() = std::numeric_limits<double>::infinity();
    EXPECT_THROW(weighted_procrustes(a, bad), InvalidArgument);
}

}  // namespace
}  // namespace gmf::geometry
