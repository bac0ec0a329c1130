// SPDX-License-Identifier: MIT
#include "gmf/estimators/icp.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "estimators/test_scene.hpp"
#include "gmf/core/error.hpp"

namespace gmf::estimators {
namespace {

TEST(ICP, RefinesACoarseEstimate) {
    // Two independent samplings of the same scene: no exact point pairs, as with real scans.
    const PointCloud tgt = test::make_scene(1, 40000);
    Rng rng(2);
    const Eigen::Matrix4d T = test::random_rigid(rng, M_PI, 2.0);
    const PointCloud src = transformed(test::make_scene(3, 40000), inverse_rigid(T));
    // Start 2 degrees and 3 cm off.
    const Eigen::Matrix4d off = make_transform(
        Eigen::AngleAxisd(2.0 * M_PI / 180.0, Eigen::Vector3d(0.3, 1, 0.2).normalized())
            .toRotationMatrix(),
        {0.02, -0.02, 0.01});
    const Eigen::Matrix4d init = off * T;
    ASSERT_GT(test::rotation_error_deg(init, T), 1.9);
    for (bool plane : {true, false}) {
        ICPOptions o;
        o.point_to_plane = plane;
        o.max_correspondence_distance = 0.1;
        o.max_iterations = 50;
        const RegistrationResult r = icp_refine(src, tgt, init, o);
        ASSERT_TRUE(r.valid) << r.reason;
        EXPECT_LT(test::rotation_error_deg(r.T_tgt_src, T), 0.3) << "point_to_plane " << plane;
        EXPECT_LT(test::translation_error_m(r.T_tgt_src, T), 0.01) << "point_to_plane " << plane;
        EXPECT_GT(r.num_inliers, 35000u);
        EXPECT_TRUE(r.inlier_mask.empty());
    }
}

TEST(ICP, NoOverlapAndBadInput) {
    const PointCloud a = test::make_scene(4, 2000);
    const PointCloud far = transformed(a, make_transform(Eigen::Matrix3d::Identity(), {100, 0, 0}));
    const RegistrationResult r = icp_refine(a, far, Eigen::Matrix4d::Identity());
    EXPECT_FALSE(r.valid);
    EXPECT_NE(r.reason.find("no source point"), std::string::npos) << r.reason;
    PointCloud empty;
    EXPECT_THROW(icp_refine(empty, a, Eigen::Matrix4d::Identity()), InvalidArgument);
    Eigen::Matrix4d scaled = Eigen::Matrix4d::Identity();
    scaled(0, 0) = 2.0;
    EXPECT_THROW(icp_refine(a, a, scaled), InvalidArgument);
    ICPOptions o;
    o.max_iterations = 0;
    EXPECT_THROW(icp_refine(a, a, Eigen::Matrix4d::Identity(), o), InvalidArgument);
}

}  // namespace
}  // namespace gmf::estimators
