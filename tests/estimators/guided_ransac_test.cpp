// SPDX-License-Identifier: MIT
// RANSAC with samples drawn by per-correspondence weights (a learned classifier's inlier
// probabilities): good weights stop it early, wrong ones cost at most the uniform share's
// budget, a seed gives one answer for any thread count, and bad weights are errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <iostream>

#include "estimators/test_scene.hpp"
#include "gmf/core/error.hpp"
#include "gmf/correspondence/labels.hpp"
#include "gmf/estimators/ransac.hpp"
#include "gmf/io/correspondence_file.hpp"
#include "test_data.hpp"

namespace gmf::estimators {
namespace {

// A classifier that is right most of the time: p = hit on true inliers, miss elsewhere, with
// seeded noise of +-0.1.
std::vector<double> noisy_probabilities(const std::vector<std::uint8_t>& labels, double hit,
                                        double miss, std::uint64_t seed) {
    Rng rng(seed);
    std::vector<double> p(labels.size());
    for (std::size_t i = 0; i < p.size(); ++i) {
        p[i] = std::clamp((labels[i] ? hit : miss) + rng.uniform(-0.1, 0.1), 0.0, 1.0);
    }
    return p;
}

TEST(GuidedRANSAC, GoodWeightsFindTheTransformInTheFirstBlocks) {
    // 2% inliers: plain RANSAC's adaptive bound (~8.6e5 samples) is far above its 50k budget.
    const auto [T, c] = test::rigid_problem(21, 2000, 40, 0.01);
    const std::vector<double> p =
        noisy_probabilities(test::first_labelled(c.size(), 40), 0.8, 0.15, 23);
    RANSACOptions o;
    o.seed = 4;
    const RegistrationResult g = guided_ransac(c, p, o);
    ASSERT_TRUE(g.valid) << g.reason;
    EXPECT_TRUE(test::near_transform(g.T_tgt_src, T, 1.0, 0.02));
    EXPECT_GE(g.num_inliers, 40u);
    // The inliers hold a share m ~ 32 / (32 + 294) ~ 0.098 of the weight, so half the samples
    // (the weighted ones) are all-inlier with chance ~m^3 ~ 9.4e-4: the 0.999 stop comes at
    // ln(0.001) / ln(1 - 0.5 * 9.4e-4) ~ 14.7k samples, against plain RANSAC's 50k cap.
    EXPECT_GT(g.iterations, 12000);
    EXPECT_LT(g.iterations, 17000);
    const RegistrationResult u = ransac(c, o);
    EXPECT_EQ(u.iterations, 50000);
    std::cout << "[ guided ] 2% inliers: guided " << g.iterations << " samples, uniform "
              << u.iterations << "\n";
}

TEST(GuidedRANSAC, WrongWeightsCostAtMostTheUniformShare) {
    // Adversarial weights (all on the outliers): only the uniform half of the samples can find
    // the 20% inliers; the stop accounts for that, so it still reaches the confidence.
    const auto [T, c] = test::rigid_problem(31, 500, 100, 0.01);
    std::vector<double> p(c.size(), 1.0);
    std::fill(p.begin(), p.begin() + 100, 0.0);
    RANSACOptions o;
    o.seed = 6;
    const RegistrationResult u = ransac(c, o);
    const RegistrationResult g = guided_ransac(c, p, o);
    ASSERT_TRUE(u.valid && g.valid) << u.reason << " / " << g.reason;
    EXPECT_LT(test::rotation_error_deg(g.T_tgt_src, T), 1.0);
    EXPECT_EQ(g.inlier_mask, u.inlier_mask);
    // Uniform needs log(0.001) / log(1 - 0.2^3) ~ 860 samples (2 blocks); at a uniform share of
    // 0.5 the bound doubles (~1700, 4 blocks).
    EXPECT_LE(u.iterations, 1024);
    EXPECT_GT(g.iterations, u.iterations);
    EXPECT_LE(g.iterations, 2048);
    // All samples uniform: the same bound as plain RANSAC.
    RANSACOptions all_uniform = o;
    all_uniform.uniform_fraction = 1.0;
    EXPECT_EQ(guided_ransac(c, p, all_uniform).iterations, u.iterations);
}

TEST(GuidedRANSAC, DeterministicForASeedAndAnyThreadCount) {
    const auto [T, c] = test::rigid_problem(41, 1500, 60, 0.02);
    const std::vector<double> p =
        noisy_probabilities(test::first_labelled(c.size(), 60), 0.6, 0.3, 43);
    RANSACOptions o;
    o.seed = 9;
    o.refine_iterations = 0;  // the raw best sample shows the draws
    const auto [a, b] =
        test::with_one_then_many_threads([&c = c, &p, &o] { return guided_ransac(c, p, o); });
    ASSERT_TRUE(a.valid) << a.reason;
    EXPECT_EQ(a.T_tgt_src, b.T_tgt_src);
    EXPECT_EQ(a.inlier_mask, b.inlier_mask);
    EXPECT_EQ(a.iterations, b.iterations);
    o.seed = 10;
    const RegistrationResult other = guided_ransac(c, p, o);
    ASSERT_TRUE(other.valid);
    EXPECT_NE(other.T_tgt_src, a.T_tgt_src);
}

TEST(GuidedRANSAC, WeightsThatCannotGuideLeaveItUniform) {
    const auto [T, c] = test::rigid_problem(51, 400, 80, 0.01);
    RANSACOptions o;
    o.seed = 2;
    const RegistrationResult u = ransac(c, o);
    // Fewer than 3 positive weights give no distinct triple: exactly plain RANSAC's draws.
    std::vector<double> two(c.size(), 0.0);
    two[0] = two[1] = 1.0;
    const RegistrationResult g = guided_ransac(c, two, o);
    EXPECT_EQ(g.T_tgt_src, u.T_tgt_src);
    EXPECT_EQ(g.iterations, u.iterations);
}

TEST(GuidedRANSAC, BadInput) {
    Rng rng(61);
    const Eigen::Matrix4d T = test::random_rigid(rng, 1.0, 1.0);
    const Correspondences c = test::make_correspondences(62, 50, 50, T);
    const auto message = [&](const std::vector<double>& w, RANSACOptions o = {}) {
        try {
            guided_ransac(c, w, o);
        } catch (const InvalidArgument& e) {
            return std::string(e.what());
        }
        return std::string("no error");
    };
    EXPECT_NE(message(std::vector<double>(49, 1.0)).find("49 sampling weights for 50"),
              std::string::npos);
    std::vector<double> w(50, 1.0);
    w[7] = -1.0;
    EXPECT_NE(message(w).find("sampling weight 7"), std::string::npos) << message(w);
    w[7] = std::nan("");
    EXPECT_NE(message(w).find("sampling weight 7"), std::string::npos);
    RANSACOptions o;
    o.uniform_fraction = 1.5;
    EXPECT_NE(message(std::vector<double>(50, 1.0), o).find("uniform_fraction"),
              std::string::npos);
    // Degenerate sets are rejected as by ransac(), with the guided name.
    Correspondences line;
    for (int i = 0; i < 20; ++i) {
        line.src.push_back({double(i), 0, 0});
        line.tgt.push_back({double(i), 1, 0});
    }
    const RegistrationResult r = guided_ransac(line, std::vector<double>(20, 1.0));
    EXPECT_FALSE(r.valid);
    EXPECT_NE(r.reason.find("collinear"), std::string::npos) << r.reason;
}

// MAC's real FPFH correspondences of redkitchen 24-59 (5,678, 3.7% inliers) with a mediocre
// classifier (0.6 on inliers, 0.3 on outliers, +-0.1 noise): guided RANSAC registers the pair in
// a fraction of the 50k samples plain RANSAC spends.
TEST(GuidedRANSAC, RealFpfhCorrespondences) {
    const auto dir = test::real_data("3dmatch_fragments_redkitchen/mac_fpfh_correspondences_24_59");
    GMF_REQUIRE_DATA(dir);
    const auto [c, T_gt] = test::read_correspondence_set(dir);
    const auto labels = correspondence::inlier_labels(c, T_gt, 0.10);
    const std::vector<double> p = noisy_probabilities(labels, 0.6, 0.3, 7);
    RANSACOptions o;
    o.seed = 0;
    const RegistrationResult g = guided_ransac(c, p, o);
    ASSERT_TRUE(g.valid) << g.reason;
    EXPECT_TRUE(test::near_transform(g.T_tgt_src, T_gt, 15.0, 0.30));
    EXPECT_LT(g.iterations, 50000);
    std::cout << "[ guided ] MAC 24-59: " << g.iterations << " samples, " << g.num_inliers
              << " inliers\n";
}

}  // namespace
}  // namespace gmf::estimators
