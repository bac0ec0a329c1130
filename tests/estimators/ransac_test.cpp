// SPDX-License-Identifier: MIT
#include "gmf/estimators/ransac.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "estimators/test_scene.hpp"
#include "gmf/core/error.hpp"
#include "gmf/correspondence/labels.hpp"
#include "gmf/io/correspondence_file.hpp"

namespace gmf::estimators {
namespace {

TEST(RANSAC, RecoversTransformAtTenPercentInliers) {
    const auto [T, c] = test::rigid_problem(1, 2000, 200, 0.01);
    RANSACOptions o;
    o.seed = 3;
    const RegistrationResult r = ransac(c, o);
    ASSERT_TRUE(r.valid) << r.reason;
    EXPECT_TRUE(test::near_transform(r.T_tgt_src, T, 1.0, 0.02));
    // Every true inlier (noise 1 cm << 10 cm) is found; random pairs rarely land within 10 cm.
    EXPECT_EQ(test::kept_among_first(r.inlier_mask, 200), 200u);
    EXPECT_GE(r.num_inliers, 200u);
    EXPECT_LT(r.num_inliers, 260u);
    // 10% inliers: the adaptive stop needs ~6.9e3 samples at 0.999.
    EXPECT_GT(r.iterations, 3000);
    EXPECT_LT(r.iterations, 12000);
}

TEST(RANSAC, DeterministicForASeedAndAnyThreadCount) {
    const auto [T, c] = test::rigid_problem(4, 1500, 60, 0.02);
    RANSACOptions o;
    o.seed = 9;
    o.max_iterations = 20000;
    const auto [a, b] = test::with_one_then_many_threads([&c = c, &o] { return ransac(c, o); });
    const RegistrationResult b2 = ransac(c, o);
    ASSERT_TRUE(a.valid);
    EXPECT_EQ(a.T_tgt_src, b.T_tgt_src);
    EXPECT_EQ(a.inlier_mask, b.inlier_mask);
    EXPECT_EQ(a.iterations, b.iterations);
    EXPECT_EQ(b.T_tgt_src, b2.T_tgt_src);

    // The seed is used: without the least-squares refit, the best sample of another seed's
    // sequence is another triple, so another transform.
    RANSACOptions raw = o;
    raw.refine_iterations = 0;
    const RegistrationResult raw9 = ransac(c, raw);
    raw.seed = 10;
    const RegistrationResult raw10 = ransac(c, raw);
    ASSERT_TRUE(raw9.valid && raw10.valid);
    EXPECT_NE(raw9.T_tgt_src, raw10.T_tgt_src);
    // With the refit, both seeds end on the same inlier set, and a least-squares fit of one set is
    // one transform: equal results for different seeds are expected here, not a sign of an unused
    // seed (this test asserted the opposite before). Seeds 9, 10, 11 all give these 63 inliers.
    o.seed = 10;
    const RegistrationResult other = ransac(c, o);
    ASSERT_TRUE(other.valid);
    EXPECT_EQ(other.inlier_mask, a.inlier_mask);
    EXPECT_LT((other.T_tgt_src - a.T_tgt_src).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_LT(test::rotation_error_deg(a.T_tgt_src, T), 1.0);
}

TEST(RANSAC, EdgeCheckAndAdaptiveStop) {
    // All inliers: the first good sample makes w = 1 and stops after one block.
    Rng rng(6);
    const Eigen::Matrix4d T = test::random_rigid(rng, 1.0, 1.0);
    const Correspondences clean = test::make_correspondences(7, 300, 300, T);
    const RegistrationResult r = ransac(clean, {});
    ASSERT_TRUE(r.valid);
    EXPECT_EQ(r.num_inliers, 300u);
    EXPECT_LE(r.iterations, 512);
    EXPECT_LT((r.T_tgt_src - T).cwiseAbs().maxCoeff(), 1e-9);
    // Pure outliers with an edge ratio near 1: nothing passes.
    Correspondences noise;
    Rng nr(8);
    for (int i = 0; i < 100; ++i) {
        noise.src.push_back({nr.uniform(), nr.uniform(), nr.uniform()});
        noise.tgt.push_back({10 * nr.uniform(), 10 * nr.uniform(), 10 * nr.uniform()});
    }
    RANSACOptions strict;
    strict.edge_length_ratio = 0.999999;
    strict.max_iterations = 1000;
    const RegistrationResult none = ransac(noise, strict);
    EXPECT_FALSE(none.valid);
    EXPECT_EQ(none.iterations, 1000);
    EXPECT_NE(none.reason.find("edge-length"), std::string::npos) << none.reason;
}

TEST(RANSAC, BadInput) {
    const Correspondences two = test::two_correspondences();
    const RegistrationResult r = ransac(two);
    EXPECT_FALSE(r.valid);
    EXPECT_NE(r.reason.find("need at least 3"), std::string::npos);
    EXPECT_EQ(r.inlier_mask.size(), 2u);
    // Collinear correspondences: every sample is a degenerate triangle.
    Correspondences line;
    for (int i = 0; i < 20; ++i) {
        line.src.push_back({double(i), 0, 0});
        line.tgt.push_back({double(i), 1, 0});
    }
    EXPECT_FALSE(ransac(line).valid);
    Correspondences nan = two;
    nan.src.push_back({std::nan(""), 0, 0});
    nan.tgt.push_back({0, 0, 0});
    EXPECT_THROW(ransac(nan), InvalidArgument);
    RANSACOptions o;
    o.confidence = 1.5;
    EXPECT_THROW(ransac(two, o), InvalidArgument);
    o = {};
    o.max_iterations = 0;
    EXPECT_THROW(o.validate(), InvalidArgument);
    o = {};
    o.inlier_threshold = -0.1;
    EXPECT_THROW(o.validate(), InvalidArgument);
    o = {};
    o.edge_length_ratio = 1.0;
    EXPECT_THROW(o.validate(), InvalidArgument);
}

}  // namespace
}  // namespace gmf::estimators
