// SPDX-License-Identifier: MIT
#include "gmf/training/augment.hpp"

#include <gtest/gtest.h>

#include "gmf/core/error.hpp"
#include "training/training_fixtures.hpp"

namespace gmf::training {
namespace {

TEST(Augment, KeepsTheGroundTruthConsistent) {
    const auto pairs = fixtures::synthetic_pairs(1, 50, 1.0, 1);
    AugmentOptions o;
    o.max_noise = 0;  // exact: ‖T' p' − q'‖ must equal the original residual
    for (std::uint64_t seed = 0; seed < 8; ++seed) {
        auto src = pairs[0].correspondences.src, tgt = pairs[0].correspondences.tgt;
        Eigen::Matrix4d T = pairs[0].T_gt;
        Rng rng(seed);
        augment_set(&src, &tgt, &T, o, rng);
        const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
        EXPECT_NEAR((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 0.0, 1e-12);
        EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
        for (size_t i = 0; i < src.size(); ++i) {
            const auto& p0 = pairs[0].correspondences.src[i];
            const auto& q0 = pairs[0].correspondences.tgt[i];
            const double before = (pairs[0].T_gt.topLeftCorner<3, 3>() * p0 +
                                   pairs[0].T_gt.topRightCorner<3, 1>() - q0)
                                      .norm();
            const double after = (R * src[i] + T.topRightCorner<3, 1>() - tgt[i]).norm();
            // A swap inverts the motion, which scales nothing: the residual is the same.
            EXPECT_NEAR(after, before, 1e-9);
        }
    }
}

TEST(Augment, BoundsDeterminismAndDisabling) {
    Rng a(5), b(5);
    for (int k = 0; k < 20; ++k) {
        const Eigen::Matrix4d T = random_rigid_transform(a, 6.28, 0.5);
        EXPECT_TRUE(T.isApprox(random_rigid_transform(b, 6.28, 0.5)));
        const double t_max = T.topRightCorner<3, 1>().cwiseAbs().maxCoeff();
        EXPECT_LE(t_max, 0.5);
    }
    const auto pairs = fixtures::synthetic_pairs(1, 30, 0.5, 2);
    AugmentOptions o;
    auto src = pairs[0].correspondences.src, tgt = pairs[0].correspondences.tgt;
    Eigen::Matrix4d T = pairs[0].T_gt;
    o.swap = false;
    o.max_rotation = 0;
    o.max_translation = 0;
    Rng rng(1);
    augment_set(&src, &tgt, &T, o, rng);  // noise only, within ±5 mm per coordinate
    for (size_t i = 0; i < src.size(); ++i) {
        EXPECT_LE((src[i] - pairs[0].correspondences.src[i]).cwiseAbs().maxCoeff(), 0.005);
        EXPECT_LE((tgt[i] - pairs[0].correspondences.tgt[i]).cwiseAbs().maxCoeff(), 0.005);
    }
    o.enabled = false;
    auto src2 = pairs[0].correspondences.src, tgt2 = pairs[0].correspondences.tgt;
    Eigen::Matrix4d T2 = pairs[0].T_gt;
    augment_set(&src2, &tgt2, &T2, o, rng);
    EXPECT_EQ(src2, pairs[0].correspondences.src);
    EXPECT_TRUE(T2 == pairs[0].T_gt);

    AugmentOptions bad;
    bad.max_noise = -1;
    EXPECT_THROW(bad.validate(), InvalidArgument);
}

}  // namespace
}  // namespace gmf::training
