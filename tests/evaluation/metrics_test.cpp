// SPDX-License-Identifier: MIT
#include "gmf/evaluation/metrics.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <vector>

#include "gmf/core/error.hpp"

using namespace gmf::evaluation;

TEST(Metrics, RotationErrorOfKnownAngle) {
    const Eigen::Matrix3d R = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).matrix();
    EXPECT_NEAR(rotation_error_deg(R, Eigen::Matrix3d::Identity()), 0.3 * 180 / M_PI, 1e-9);
    EXPECT_NEAR(rotation_error_deg(Eigen::Matrix3d::Identity(), R), 0.3 * 180 / M_PI, 1e-9);
    EXPECT_EQ(rotation_error_deg(R, R), 0.0);  // clamped: no NaN from round-off
    const Eigen::Matrix3d flip = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ()).matrix();
    EXPECT_NEAR(rotation_error_deg(flip, Eigen::Matrix3d::Identity()), 180.0, 1e-6);
}

TEST(Metrics, TranslationError) {
    EXPECT_DOUBLE_EQ(translation_error_m({1, 2, 3}, {1, 2, 3.5}), 0.5);
}

TEST(Metrics, InlierScoresCountTruePositives) {
    // 4 true inliers, 3 predicted of which 2 are right: P = 2/3, R = 1/2, F1 = 4/7.
    const std::vector<std::uint8_t> pred = {1, 1, 1, 0, 0, 0};
    const std::vector<std::uint8_t> lab = {1, 1, 0, 1, 1, 0};
    const auto s = inlier_scores(pred, lab);
    EXPECT_EQ(s.true_positives, 2u);
    EXPECT_NEAR(s.precision, 2.0 / 3.0, 1e-12);
    EXPECT_NEAR(s.recall, 0.5, 1e-12);
    EXPECT_NEAR(s.f1, 4.0 / 7.0, 1e-12);
}

TEST(Metrics, InlierScoresEdgeCases) {
    const auto none = inlier_scores({0, 0}, {1, 0});
    EXPECT_EQ(none.precision, 0.0);
    EXPECT_EQ(none.f1, 0.0);
    EXPECT_THROW(inlier_scores({1}, {1, 0}), gmf::InvalidArgument);
}

// ROC AUC as the Mann-Whitney statistic: perfect, reversed, chance, ties and the undefined cases.
TEST(Metrics, RankingAucOfScoresAgainstLabels) {
    EXPECT_DOUBLE_EQ(ranking_auc({0.1, 0.2, 0.8, 0.9}, {0, 0, 1, 1}), 1.0);
    EXPECT_DOUBLE_EQ(ranking_auc({0.9, 0.8, 0.2, 0.1}, {0, 0, 1, 1}), 0.0);
    // 2 inliers, 3 outliers: inlier 0.5 beats 2 outliers and ties one, 0.95 beats all 3.
    EXPECT_DOUBLE_EQ(ranking_auc({0.5, 0.95, 0.2, 0.5, 0.4}, {1, 1, 0, 0, 0}), (2.5 + 3.0) / 6.0);
    EXPECT_DOUBLE_EQ(ranking_auc({0.3, 0.3, 0.3}, {1, 0, 0}), 0.5);  // a constant says nothing
    EXPECT_TRUE(std::isnan(ranking_auc({0.3, 0.4}, {1, 1})));        // one class only
    EXPECT_TRUE(std::isnan(ranking_auc({0.3}, {1, 0})));             // sizes differ
    EXPECT_TRUE(std::isnan(ranking_auc({}, {})));
    EXPECT_TRUE(std::isnan(ranking_auc({0.3, NAN}, {1, 0})));
    // Brute force over all pairs on a larger random case.
    std::vector<double> s;
    std::vector<std::uint8_t> l;
    for (int i = 0; i < 200; ++i) {
        s.push_back(double((i * 37) % 23) / 23.0);  // with ties
        l.push_back((i * 11) % 7 < 2);
    }
    double wins = 0, pairs = 0;
    for (std::size_t a = 0; a < s.size(); ++a)
        for (std::size_t b = 0; b < s.size(); ++b)
            if (l[a] && !l[b]) {
                wins += s[a] > s[b] ? 1.0 : s[a] == s[b] ? 0.5 : 0.0;
                ++pairs;
            }
    EXPECT_NEAR(ranking_auc(s, l), wins / pairs, 1e-12);
}
