// SPDX-License-Identifier: MIT
#include "gmf/estimators/svd.hpp"

#include <gtest/gtest.h>

#include "estimators/test_scene.hpp"
#include "gmf/core/error.hpp"

namespace gmf::estimators {
namespace {

TEST(SvdAll, ExactWithoutOutliersAndFailsWithThem) {
    Rng rng(1);
    const Eigen::Matrix4d T = test::random_rigid(rng, M_PI, 2.0);
    const RegistrationResult clean = svd_all(test::make_correspondences(2, 500, 500, T));
    ASSERT_TRUE(clean.valid) << clean.reason;
    EXPECT_LT((clean.T_tgt_src - T).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_EQ(clean.num_inliers, 500u);
    // 5% inliers: one least-squares fit over everything is far off (why rejection matters).
    const RegistrationResult dirty = svd_all(test::make_correspondences(3, 1000, 50, T));
    ASSERT_TRUE(dirty.valid);
    EXPECT_GT(test::rotation_error_deg(dirty.T_tgt_src, T) +
                  100.0 * test::translation_error_m(dirty.T_tgt_src, T),
              15.0);
}

TEST(SvdAll, DegenerateAndBadInput) {
    Correspondences two;
    two.src = {{0, 0, 0}, {1, 0, 0}};
    two.tgt = two.src;
    const RegistrationResult r = svd_all(two);
    EXPECT_FALSE(r.valid);
    EXPECT_NE(r.reason.find("need at least 3"), std::string::npos) << r.reason;
    EXPECT_THROW(svd_all(two, 0.0), InvalidArgument);
    two.tgt.pop_back();
    EXPECT_THROW(svd_all(two), InvalidArgument);
}

}  // namespace
}  // namespace gmf::estimators
