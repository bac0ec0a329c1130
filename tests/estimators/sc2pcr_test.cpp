// SPDX-License-Identifier: MIT
#include "gmf/estimators/sc2pcr.hpp"

#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <iostream>
#include <limits>

#include "estimators/test_scene.hpp"
#include "gmf/core/error.hpp"
#include "gmf/correspondence/labels.hpp"
#include "gmf/estimators/ransac.hpp"
#include "gmf/io/correspondence_file.hpp"
#include "test_data.hpp"

namespace gmf::estimators {
namespace {

TEST(SC2PCR, RecoversTransformAtFivePercentInliers) {
    const auto [T, c] = test::rigid_problem(1, 3000, 150, 0.01);
    const RegistrationResult r = sc2pcr(c);
    ASSERT_TRUE(r.valid) << r.reason;
    EXPECT_TRUE(test::near_transform(r.T_tgt_src, T, 1.0, 0.02));
    EXPECT_EQ(test::kept_among_first(r.inlier_mask, 150), 150u);
    EXPECT_LT(r.num_inliers, 200u);
    EXPECT_EQ(r.iterations, 600);  // seed_ratio 0.2 of 3000

    // Seeds from a classifier's scores join the eigenvector's: more hypotheses, the same answer
    // or one with more inliers.
    std::vector<double> p(c.size(), 0.1);
    std::fill(p.begin(), p.begin() + 150, 0.9);
    const RegistrationResult guided = sc2pcr(c, {}, &p);
    ASSERT_TRUE(guided.valid) << guided.reason;
    EXPECT_GT(guided.iterations, 600);
    EXPECT_GE(guided.num_inliers, r.num_inliers);
    EXPECT_LT(test::rotation_error_deg(guided.T_tgt_src, T), 1.0);
}

TEST(SC2PCR, HypothesesAreWhatItChoosesFrom) {
    const auto [T, c] = test::rigid_problem(1, 3000, 150, 0.01);
    const std::vector<SC2PCRHypothesis> h = sc2pcr_hypotheses(c);
    ASSERT_EQ(h.size(), 600u);  // every seed's consensus set fixes a transform here
    const auto best = std::max_element(h.begin(), h.end(), [](const auto& a, const auto& b) {
        return a.inliers < b.inliers;
    });
    // The best one, refined, is sc2pcr's answer: before the refit it is already close. sc2pcr
    // hands out the same list, so a later choice needs no second search.
    std::vector<SC2PCRHypothesis> handed;
    const RegistrationResult r = sc2pcr(c, {}, nullptr, &handed);
    ASSERT_EQ(handed.size(), h.size());
    for (std::size_t k = 0; k < h.size(); ++k) {
        EXPECT_EQ(handed[k].T_tgt_src, h[k].T_tgt_src) << k;
        EXPECT_EQ(handed[k].inliers, h[k].inliers) << k;
        EXPECT_EQ(handed[k].seed, h[k].seed) << k;
    }
    ASSERT_TRUE(r.valid) << r.reason;
    EXPECT_LT(test::rotation_error_deg(best->T_tgt_src, r.T_tgt_src), 1.0);
    EXPECT_LT(test::translation_error_m(best->T_tgt_src, r.T_tgt_src), 0.05);
    EXPECT_GE(best->inliers, 150u);
    EXPECT_LT(best->inliers, 200u);
    // One hypothesis per seed, each seed a distinct row; many outlier seeds fit few inliers (the
    // others' second-order neighbours lead them to the inliers' motion).
    std::vector<std::size_t> seeds;
    std::size_t weak = 0;
    for (const auto& x : h) {
        seeds.push_back(x.seed);
        weak += x.seed >= 150 && x.inliers < 20;
    }
    std::sort(seeds.begin(), seeds.end());
    EXPECT_EQ(std::unique(seeds.begin(), seeds.end()), seeds.end());
    EXPECT_LT(seeds.back(), c.size());
    EXPECT_GT(weak, 100u);
    // Too few correspondences: none, as sc2pcr says invalid.
    Correspondences two;
    two.src = {c.src[0], c.src[1]};
    two.tgt = {c.tgt[0], c.tgt[1]};
    EXPECT_TRUE(sc2pcr_hypotheses(two).empty());
}

TEST(SC2PCR, DeterministicForAnyThreadCountAndThinsLargeSets) {
    const auto [T, c] = test::rigid_problem(4, 2500, 100, 0.02);
    const auto [a, b] = test::with_one_then_many_threads([&c = c] { return sc2pcr(c); });
    ASSERT_TRUE(a.valid) << a.reason;
    EXPECT_EQ(a.T_tgt_src, b.T_tgt_src);
    EXPECT_EQ(a.inlier_mask, b.inlier_mask);

    // Thinned to 1000 of 2500 (every 2.5th): still right, and the mask covers every input.
    SC2PCROptions o;
    o.max_correspondences = 1000;
    const RegistrationResult thin = sc2pcr(c, o);
    ASSERT_TRUE(thin.valid) << thin.reason;
    EXPECT_EQ(thin.inlier_mask.size(), c.size());
    EXPECT_EQ(thin.iterations, 200);
    EXPECT_LT(test::rotation_error_deg(thin.T_tgt_src, T), 2.0);
}

TEST(SC2PCR, FewOrDegenerateCorrespondencesAreInvalidWithAReason) {
    Correspondences c;
    c.src = {{0, 0, 0}, {1, 0, 0}};
    c.tgt = c.src;
    RegistrationResult r = sc2pcr(c);
    EXPECT_FALSE(r.valid);
    EXPECT_NE(r.reason.find("need at least 3"), std::string::npos) << r.reason;
    c.src = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {3, 0, 0}};
    c.tgt = c.src;
    r = sc2pcr(c);
    EXPECT_FALSE(r.valid);
    EXPECT_NE(r.reason.find("collinear"), std::string::npos) << r.reason;
    EXPECT_EQ(r.inlier_mask, std::vector<std::uint8_t>(4, 0));
}

TEST(SC2PCR, OptionsAreChecked) {
    const Correspondences c = test::make_correspondences(1, 50, 20, Eigen::Matrix4d::Identity());
    for (const auto& bad : std::vector<std::function<void(SC2PCROptions&)>>{
             [](SC2PCROptions& o) { o.inlier_threshold = 0; },
             [](SC2PCROptions& o) { o.compatibility_threshold = -1; },
             [](SC2PCROptions& o) { o.seed_ratio = 1.5; },
             [](SC2PCROptions& o) { o.k2 = 40; },
             [](SC2PCROptions& o) { o.max_correspondences = 2; },
             [](SC2PCROptions& o) { o.power_iterations = 0; }}) {
        SC2PCROptions o;
        bad(o);
        EXPECT_THROW(sc2pcr(c, o), InvalidArgument);
    }
    const std::vector<double> short_scores(10, 0.5);
    EXPECT_THROW(sc2pcr(c, {}, &short_scores), InvalidArgument);
    std::vector<double> inf_scores(c.size(), 0.5);
    inf_scores[4] = std::numeric_limits<double>::infinity();
    EXPECT_THROW(sc2pcr(c, {}, &inf_scores), InvalidArgument);
    Correspondences nan = c;
    nan.src[3].x() = std::nan("");
    EXPECT_THROW(sc2pcr(nan), InvalidArgument);
}

// MAC's real FPFH correspondences between redkitchen fragments 24 and 59: 5,678 pairs, 210 (3.7%)
// inliers. SC²-PCR registers them, and finds more of the true inliers than RANSAC-50k does.
TEST(SC2PCR, RegistersTheRealMacCorrespondences) {
    const auto dir = test::real_data("3dmatch_fragments_redkitchen/mac_fpfh_correspondences_24_59");
    GMF_REQUIRE_DATA(dir);
    const auto [c, T_gt] = test::read_correspondence_set(dir);
    const auto labels = correspondence::inlier_labels(c, T_gt, 0.10);
    const auto t0 = std::chrono::steady_clock::now();
    const RegistrationResult r = sc2pcr(c);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    ASSERT_TRUE(r.valid) << r.reason;
    const double re = test::rotation_error_deg(r.T_tgt_src, T_gt);
    const double te = test::translation_error_m(r.T_tgt_src, T_gt);
    std::size_t tp = 0;
    for (std::size_t i = 0; i < c.size(); ++i) tp += r.inlier_mask[i] && labels[i];
    std::cout << "[ MAC 24-59 ] SC2-PCR RE " << re << " deg, TE " << te * 100 << " cm, "
              << r.num_inliers << " inliers (" << tp << " true of 210), " << ms << " ms, "
              << omp_get_max_threads() << " threads\n";
    EXPECT_LT(re, 5.0);
    EXPECT_LT(te, 0.10);
    EXPECT_GT(double(tp) / double(r.num_inliers), 0.8);
    EXPECT_GT(tp, 180u);
}

}  // namespace
}  // namespace gmf::estimators
