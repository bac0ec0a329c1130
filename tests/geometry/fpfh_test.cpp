// SPDX-License-Identifier: MIT
#include "gmf/geometry/fpfh.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "estimators/test_scene.hpp"
#include "gmf/core/error.hpp"
#include "gmf/geometry/normals.hpp"
#include "gmf/geometry/voxel.hpp"
#include "gmf/io/ply.hpp"
#include "test_data.hpp"

namespace gmf::geometry {
namespace {

TEST(FPFH, KeypointsShapeAndNormalisation) {
    const PointCloud raw = test::make_scene(21, 60000, 0.002);
    const Keypoints kp = fpfh_keypoints(raw);
    const PointCloud voxels = voxel_down_sample(raw, 0.05);
    EXPECT_EQ(kp.cloud.size(), voxels.size());
    ASSERT_EQ(std::size_t(kp.features.rows()), kp.cloud.size());
    ASSERT_EQ(kp.features.cols(), kFPFHDim);
    ASSERT_EQ(kp.cloud.normals.size(), kp.cloud.size());
    EXPECT_EQ(kp.cloud.colors.size(), kp.cloud.size());
    std::size_t unit = 0;
    for (Eigen::Index i = 0; i < kp.features.rows(); ++i) {
        const float len = kp.features.row(i).norm();
        EXPECT_GE(kp.features.row(i).minCoeff(), 0.0f);
        unit += std::abs(len - 1.0f) < 1e-5f;
    }
    EXPECT_EQ(unit, kp.cloud.size());
    for (const auto& n : kp.cloud.normals) {
        EXPECT_NEAR(n.norm(), 1.0, 1e-9);
    }
    // Normals point towards the origin (the sensor).
    std::size_t towards = 0;
    for (std::size_t i = 0; i < kp.cloud.size(); ++i) {
        towards += kp.cloud.normals[i].dot(-kp.cloud.points[i]) >= 0.0;
    }
    EXPECT_EQ(towards, kp.cloud.size());
    // Without normalisation each of the 3 sub-histograms sums to 200: Open3D's FPFH is the point's
    // own SPFH (each part sums to 100) plus the 1/d^2-weighted mean of its neighbours' SPFHs
    // (rescaled to sum 100 per part). spec §6's L2 normalisation is then over the whole 33-d row.
    FPFHOptions raw_hist;
    raw_hist.l2_normalize = false;
    const Descriptors h = compute_fpfh(kp.cloud, raw_hist);
    ASSERT_EQ(h.rows(), kp.features.rows());
    for (Eigen::Index i = 0; i < std::min<Eigen::Index>(h.rows(), 200); ++i) {
        for (int part = 0; part < 3; ++part) {
            EXPECT_NEAR(h.row(i).segment(part * 11, 11).sum(), 200.0f, 1e-3f) << i;
        }
        const Eigen::RowVectorXf unit = h.row(i) / h.row(i).norm();
        EXPECT_LT((kp.features.row(i) - unit).cwiseAbs().maxCoeff(), 1e-6f) << i;
    }
}

TEST(FPFH, InvariantToRigidMotion) {
    PointCloud cloud = voxel_down_sample(test::make_scene(22, 30000, 0.001), 0.05);
    NormalOptions no;
    no.orient_towards = {1.5, 1.5, 3.0};
    PointCloud a = cloud;
    estimate_normals(a, no);

    Rng rng(23);
    const Eigen::Matrix4d T = test::random_rigid(rng, M_PI, 3.0);
    PointCloud b = transformed(cloud, T);
    NormalOptions nb = no;
    nb.orient_towards = apply(T, no.orient_towards);
    estimate_normals(b, nb);

    const Descriptors fa = compute_fpfh(a), fb = compute_fpfh(b);
    ASSERT_EQ(fa.rows(), fb.rows());
    // The normals agree to round-off (~1e-11), but the descriptor is a histogram: a pair feature
    // that lies within round-off of a bin edge can land in the neighbouring bin after the motion.
    // One such move shifts 100 / n_neighbours (~1.3 of a raw row norm of ~350) between two bins
    // of that point's SPFH, and spreads less to its neighbours' FPFH. Measured here: 75 of 8438
    // rows differ by more than 1e-4, the worst by 0.0065 (one such move). So: almost every row
    // is equal, and none moves by more than a few such steps.
    std::size_t equal = 0;
    float worst = 0.0f;
    for (Eigen::Index i = 0; i < fa.rows(); ++i) {
        const float d = (fa.row(i) - fb.row(i)).cwiseAbs().maxCoeff();
        worst = std::max(worst, d);
        equal += d < 1e-4f;
    }
    EXPECT_GT(double(equal) / double(fa.rows()), 0.97) << equal << " of " << fa.rows();
    EXPECT_LT(worst, 0.03f);
    // And the features do discriminate: distinct points have distinct descriptors.
    EXPECT_GT((fa.row(0) - fa.row(fa.rows() / 2)).norm(), 1e-2f);
}

float worst_row_difference(const Descriptors& a, const Descriptors& b) {
    return a.rows() == 0 ? 0.0f : (a - b).cwiseAbs().maxCoeff();
}

TEST(FPFH, MatchesOpen3dOnARealFragmentForAnyThreadCount) {
    const auto path = test::real_data(
        "3dmatch_fragments_redkitchen/geotransformer_demo_pair_0_6/cloud_bin_0.ply");
    GMF_REQUIRE_DATA(path);
    PointCloud cloud = voxel_down_sample(io::read_ply(path), 0.05);
    estimate_normals(cloud);
    // Given the same normals, our FPFH is Open3D's: same neighbourhoods, same angle expressions,
    // same bins; only the summation order of the weighted mean may differ (float output).
    const Descriptors ours = compute_fpfh(cloud), ref = detail::compute_fpfh_open3d(cloud);
    ASSERT_EQ(ours.rows(), ref.rows());
    EXPECT_LT(worst_row_difference(ours, ref), 1e-6f);
    FPFHOptions raw;
    raw.l2_normalize = false;
    EXPECT_LT(
        worst_row_difference(compute_fpfh(cloud, raw), detail::compute_fpfh_open3d(cloud, raw)),
        1e-4f);  // raw rows have norm ~350
    const auto [one, many] = test::with_one_then_many_threads([&] { return compute_fpfh(cloud); });
    EXPECT_EQ(worst_row_difference(one, many), 0.0f);
    EXPECT_EQ(worst_row_difference(one, ours), 0.0f);
}

TEST(FPFH, SameResultWhenNeighbourListsAreNotKept) {
    // Past its memory bound compute_fpfh searches the neighbourhoods again in the second pass
    // instead of keeping them; a bound of 0 forces that path.
    PointCloud cloud = voxel_down_sample(test::make_scene(27, 30000, 0.002), 0.05);
    estimate_normals(cloud);
    FPFHOptions raw;
    raw.l2_normalize = false;
    const Descriptors kept = compute_fpfh(cloud, raw);
    const Descriptors searched = detail::compute_fpfh(cloud, raw, 0);
    ASSERT_EQ(kept.rows(), searched.rows());
    EXPECT_EQ(worst_row_difference(kept, searched), 0.0f);
    EXPECT_GT(kept.row(0).norm(), 100.0f);
    // The default bound keeps ~100 MB of lists: 2^23 entries, so a 5 cm fragment is far inside it.
    EXPECT_LT(cloud.size() * std::size_t(raw.feature_max_nn), std::size_t(1) << 23);
}

TEST(FPFH, IsolatedPointsGetZeroRows) {
    PointCloud c;
    c.points = {{0, 0, 0}, {5, 0, 0}, {5.1, 0, 0}, {5, 0.1, 0}};
    c.normals.assign(4, Eigen::Vector3d(0, 0, 1));
    const Descriptors f = compute_fpfh(c);
    EXPECT_EQ(f.row(0).norm(), 0.0f);  // nothing within 0.25 m
    for (int i = 1; i < 4; ++i) EXPECT_NEAR(f.row(i).norm(), 1.0f, 1e-6f);
    EXPECT_EQ(worst_row_difference(f, detail::compute_fpfh_open3d(c)), 0.0f);
}

TEST(FPFH, BadInput) {
    PointCloud empty;
    EXPECT_THROW(fpfh_keypoints(empty), InvalidArgument);
    PointCloud nan_cloud = test::make_scene(24, 1000);
    nan_cloud.points[10].z() = std::nan("");
    EXPECT_THROW(fpfh_keypoints(nan_cloud), InvalidArgument);
    // Two points end up in two voxels: too few keypoints.
    PointCloud two;
    two.points = {{0, 0, 0}, {1, 0, 0}};
    EXPECT_THROW(fpfh_keypoints(two), InvalidArgument);
    // compute_fpfh needs normals, finite ones.
    EXPECT_THROW(compute_fpfh(test::make_scene(25, 100)), InvalidArgument);
    PointCloud bad_normal = test::make_scene(25, 100);
    bad_normal.normals.assign(bad_normal.size(), Eigen::Vector3d(0, 0, 1));
    bad_normal.normals[7].x() = std::nan("");
    EXPECT_THROW(compute_fpfh(bad_normal), InvalidArgument);
    FPFHOptions o;
    o.feature_radius = -1;
    EXPECT_THROW(o.validate(), InvalidArgument);
    o = {};
    o.voxel_size = std::nan("");
    EXPECT_THROW(fpfh_keypoints(test::make_scene(26, 100), o), InvalidArgument);
    o = {};
    o.normal_max_nn = 1;
    EXPECT_THROW(o.validate(), InvalidArgument);
    FPFHOptions{}.validate();
}

}  // namespace
}  // namespace gmf::geometry
