// SPDX-License-Identifier: MIT
// Free-space verification (pipeline/free_space_verification.hpp) on a planted pair: a scene seen
// by its camera (a back wall 3 m ahead and a box before it), the same scan as target, and
// correspondences where a consistent false set (the scan slid 0.8 m towards the camera) outvotes
// the true one. The inlier count picks the false set; free space, which that slide puts the wall
// into, picks the truth; a floor above the truth's share, or a cloud outside its camera's view,
// leaves the estimate alone.
#include "gmf/pipeline/free_space_verification.hpp"

#include <gtest/gtest.h>

#include "gmf/core/error.hpp"
#include "gmf/core/rng.hpp"
#include "gmf/core/transform.hpp"
#include "gmf/estimators/sc2pcr.hpp"
#include "gmf/evaluation/metrics.hpp"

namespace gmf::pipeline {
namespace {

// A 3 × 2.2 m wall at z = 3 and a 0.6 m box face at z = 2, on a 2 cm grid, in the camera frame.
PointCloud free_space_scene() {
    PointCloud c;
    for (double x = -1.5; x <= 1.5; x += 0.02) {
        for (double y = -1.1; y <= 1.1; y += 0.02) {
            const bool box = std::abs(x - 0.4) < 0.3 && std::abs(y) < 0.3;
            c.points.emplace_back(x, y, box ? 2.0 : 3.0);
        }
    }
    return c;
}

struct PlantedPair {
    PointCloud cloud;
    Correspondences c;
    Eigen::Matrix4d T_false = Eigen::Matrix4d::Identity();
};

// 40 true matches (the identity), 60 of the false slide, 100 random; τ = 10 cm.
PlantedPair free_space_pair() {
    PlantedPair p;
    p.cloud = free_space_scene();
    p.T_false(2, 3) = -0.8;
    Rng rng(5);
    const auto pick = [&] { return p.cloud.points[rng.index(p.cloud.size())]; };
    for (int i = 0; i < 200; ++i) {
        const Eigen::Vector3d s = pick();
        const Eigen::Vector3d t = i < 40 ? s : i < 100 ? apply(p.T_false, s) : pick();
        p.c.src.push_back(s);
        p.c.tgt.push_back(t);
    }
    return p;
}

bool near_identity(const Eigen::Matrix4d& T) {
    return evaluation::rotation_error_deg(T.topLeftCorner<3, 3>(), Eigen::Matrix3d::Identity()) <
               1.0 &&
           T.topRightCorner<3, 1>().norm() < 0.01;
}

TEST(FreeSpaceVerification, TheFalseSetThatOutvotesTheTruthLoses) {
    const PlantedPair p = free_space_pair();
    // The eigenvector's seeds all lie in the dominant (false) set; with more seeds the truth's
    // hypothesis is among SC²-PCR's, as it is on 91% of the val pairs (docs/training.md).
    estimators::SC2PCROptions search;
    search.seed_ratio = 0.6;
    estimators::RegistrationResult estimate = estimators::sc2pcr(p.c, search);
    ASSERT_TRUE(estimate.valid);
    ASSERT_NEAR(estimate.T_tgt_src(2, 3), -0.8, 0.02);  // the count is fooled
    FreeSpaceVerificationOptions o;
    o.enabled = true;
    const FreeSpaceView view = make_free_space_view(p.cloud, o);
    ASSERT_TRUE(view.usable()) << view.reason;
    const FreeSpaceVerification v =
        verify_free_space(view, view, p.c, o, search, 0.10, 5, &estimate);
    EXPECT_TRUE(v.ran);
    EXPECT_TRUE(v.changed);
    EXPECT_GE(v.candidates, 2u);
    EXPECT_GT(v.estimate_violation, 0.2);  // most of the slid wall lies in the seen-through space
    EXPECT_LT(v.violation, 0.01);
    EXPECT_TRUE(near_identity(estimate.T_tgt_src)) << estimate.T_tgt_src;
    EXPECT_EQ(estimate.num_inliers, 40u);
    EXPECT_EQ(estimate.selected, "free-space");
    std::size_t in_mask = 0;
    for (std::size_t i = 0; i < 40; ++i) in_mask += estimate.inlier_mask[i];
    EXPECT_EQ(in_mask, 40u);

    // The estimate's own search handed over gives the same choice without searching again.
    std::vector<estimators::SC2PCRHypothesis> handed;
    estimators::RegistrationResult reused = estimators::sc2pcr(p.c, search, nullptr, &handed);
    const FreeSpaceVerification again =
        verify_free_space(view, view, p.c, o, search, 0.10, 5, &reused, &handed);
    EXPECT_TRUE(again.changed);
    EXPECT_EQ(again.candidates, v.candidates);
    EXPECT_EQ(again.violation, v.violation);
    EXPECT_EQ(reused.T_tgt_src, estimate.T_tgt_src);
    EXPECT_EQ(reused.inlier_mask, estimate.inlier_mask);

    // With a floor above the truth's share (40 / 60) only the false set competes: kept.
    estimators::RegistrationResult kept = estimators::sc2pcr(p.c, search);
    o.min_relative_inliers = 0.7;
    const FreeSpaceVerification strict =
        verify_free_space(view, view, p.c, o, search, 0.10, 5, &kept);
    EXPECT_TRUE(strict.ran);
    EXPECT_FALSE(strict.changed);
    EXPECT_NEAR(kept.T_tgt_src(2, 3), -0.8, 0.02);
}

TEST(FreeSpaceVerification, ACloudOutsideItsCameraIsSkipped) {
    const PlantedPair p = free_space_pair();
    FreeSpaceVerificationOptions o;
    PointCloud behind = p.cloud;
    for (auto& q : behind.points) q.z() = -q.z();  // behind the camera: not a view of its frame
    const FreeSpaceView away = make_free_space_view(behind, o);
    EXPECT_FALSE(away.usable());
    EXPECT_NE(away.reason.find("reference camera"), std::string::npos) << away.reason;
    estimators::RegistrationResult estimate = estimators::sc2pcr(p.c);
    const Eigen::Matrix4d before = estimate.T_tgt_src;
    const FreeSpaceVerification v =
        verify_free_space(make_free_space_view(p.cloud, o), away, p.c, o, {}, 0.10, 5, &estimate);
    EXPECT_FALSE(v.ran);
    EXPECT_NE(v.skipped.find("target"), std::string::npos) << v.skipped;
    EXPECT_EQ(estimate.T_tgt_src, before);
    o.min_relative_inliers = 2;
    EXPECT_THROW(make_free_space_view(p.cloud, o), InvalidArgument);
    EXPECT_THROW(make_free_space_view(PointCloud{}, FreeSpaceVerificationOptions{}),
                 InvalidArgument);
}

}  // namespace
}  // namespace gmf::pipeline
