// SPDX-License-Identifier: MIT
// The classical spine on a real 3DMatch pair: FPFH keypoints -> NN matching -> RANSAC (spec §6).
#include <gtest/gtest.h>
#include <omp.h>

#include <chrono>

#include "estimators/test_scene.hpp"
#include "gmf/correspondence/labels.hpp"
#include "gmf/correspondence/matching.hpp"
#include "gmf/estimators/icp.hpp"
#include "gmf/estimators/ransac.hpp"
#include "gmf/geometry/fpfh.hpp"
#include "gmf/io/ply.hpp"
#include "test_data.hpp"

namespace gmf::estimators {
namespace {

double ms_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

TEST(RealRegistration, FpfhNnRansacOnGeoTransformerPair0And6) {
    const auto dir = test::real_data("3dmatch_fragments_redkitchen/geotransformer_demo_pair_0_6");
    GMF_REQUIRE_DATA(dir);
    const PointCloud tgt_raw = io::read_ply(dir / "cloud_bin_0.ply");
    const PointCloud src_raw = io::read_ply(dir / "cloud_bin_6.ply");
    ASSERT_EQ(tgt_raw.size(), 18977u);
    ASSERT_EQ(src_raw.size(), 15953u);
    const Eigen::Matrix4d T_gt = test::read_matrix4_txt((dir / "gt_T_0_6.txt").string());

    auto t0 = std::chrono::steady_clock::now();
    const geometry::Keypoints src = geometry::fpfh_keypoints(src_raw);
    const geometry::Keypoints tgt = geometry::fpfh_keypoints(tgt_raw);
    const Correspondences c = correspondence::match_descriptors(src, tgt);
    const double feature_ms = ms_since(t0);
    ASSERT_EQ(c.size(), src.cloud.size());
    const auto labels = correspondence::inlier_labels(c, T_gt, 0.10);
    const double ir = correspondence::inlier_ratio(labels);

    t0 = std::chrono::steady_clock::now();
    RANSACOptions o;
    o.seed = 0;
    const RegistrationResult r = ransac(c, o);
    const double ransac_ms = ms_since(t0);
    ASSERT_TRUE(r.valid) << r.reason;
    const double re = test::rotation_error_deg(r.T_tgt_src, T_gt);
    const double te = test::translation_error_m(r.T_tgt_src, T_gt);
    std::cout << "[ 3DMatch 0-6 ] keypoints " << src.cloud.size() << " / " << tgt.cloud.size()
              << ", inlier ratio " << 100.0 * ir << "% ("
              << std::count(labels.begin(), labels.end(), 1) << "), RANSAC RE " << re << " deg TE "
              << 100.0 * te << " cm, " << r.num_inliers << " inliers, " << r.iterations
              << " it; features+matching " << feature_ms << " ms, RANSAC " << ransac_ms << " ms, "
              << omp_get_max_threads() << " threads\n";
    // FPFH on a 35%-overlap pair gives a few percent inliers (spec §1: ~7% on 3DMatch).
    EXPECT_GT(ir, 0.01);
    EXPECT_LT(ir, 0.20);
    EXPECT_LT(re, 15.0);
    EXPECT_LT(te, 0.30);

    // ICP on the full-resolution clouds tightens the estimate.
    ICPOptions io;
    io.max_correspondence_distance = 0.05;
    const RegistrationResult refined = icp_refine(src_raw, tgt_raw, r.T_tgt_src, io);
    ASSERT_TRUE(refined.valid) << refined.reason;
    const double re2 = test::rotation_error_deg(refined.T_tgt_src, T_gt);
    const double te2 = test::translation_error_m(refined.T_tgt_src, T_gt);
    std::cout << "[ 3DMatch 0-6 ] after ICP: RE " << re2 << " deg TE " << 100.0 * te2 << " cm\n";
    EXPECT_LT(re2, 5.0);
    EXPECT_LT(te2, 0.10);
}

}  // namespace
}  // namespace gmf::estimators
