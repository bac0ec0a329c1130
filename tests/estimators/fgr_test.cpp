// SPDX-License-Identifier: MIT
#include "gmf/estimators/fgr.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "estimators/test_scene.hpp"
#include "gmf/core/error.hpp"

namespace gmf::estimators {
namespace {

TEST(FGR, RecoversTransformWithOutliers) {
    Rng rng(1);
    const Eigen::Matrix4d T = test::random_rigid(rng, 1.5, 1.0);
    // 40% inliers with 5 mm noise.
    const Correspondences c = test::make_correspondences(2, 1000, 400, T, 0.005);
    const RegistrationResult r = fgr(c);
    ASSERT_TRUE(r.valid) << r.reason;
    EXPECT_TRUE(test::near_transform(r.T_tgt_src, T, 1.0, 0.03));
    EXPECT_GE(r.num_inliers, 400u);
    EXPECT_EQ(r.inlier_mask.size(), c.size());
    EXPECT_EQ(r.iterations, 64);
    // Seeded: the same seed gives the same transform.
    EXPECT_EQ(fgr(c).T_tgt_src, r.T_tgt_src);
}

TEST(FGR, BadInput) {
    Correspondences few;
    for (int i = 0; i < 9; ++i) {
        few.src.push_back({double(i), double(i * i), 0});
        few.tgt.push_back(few.src.back());
    }
    const RegistrationResult r = fgr(few);
    EXPECT_FALSE(r.valid);
    EXPECT_NE(r.reason.find("at least 10"), std::string::npos) << r.reason;
    Correspondences same;
    for (int i = 0; i < 20; ++i) {
        same.src.push_back({1, 1, 1});
        same.tgt.push_back({2, 2, 2});
    }
    EXPECT_FALSE(fgr(same).valid);
    FGROptions o;
    o.division_factor = 1.0;
    EXPECT_THROW(fgr(few, o), InvalidArgument);
    o = {};
    o.tuple_scale = 1.2;
    EXPECT_THROW(o.validate(), InvalidArgument);
    o = {};
    o.iteration_number = 0;
    EXPECT_THROW(o.validate(), InvalidArgument);
    few.src[0].x() = std::nan("");
    EXPECT_THROW(fgr(few), InvalidArgument);
}

}  // namespace
}  // namespace gmf::estimators
