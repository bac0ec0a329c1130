// SPDX-License-Identifier: MIT
#include "gmf/evaluation/metrics.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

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
