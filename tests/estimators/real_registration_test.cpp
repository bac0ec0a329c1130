// SPDX-License-Identifier: MIT
// The classical spine on real 3DMatch data (7-scenes-redkitchen, evaluation only): the gt.log
// ground truth, RANSAC on MAC's real FPFH correspondences, and FPFH keypoints -> NN matching ->
// RANSAC -> ICP on the GeoTransformer pair 0-6 (spec §6).
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>

#include "estimators/test_scene.hpp"
#include "gmf/core/transform.hpp"
#include "gmf/correspondence/labels.hpp"
#include "gmf/correspondence/matching.hpp"
#include "gmf/estimators/icp.hpp"
#include "gmf/estimators/ransac.hpp"
#include "gmf/estimators/svd.hpp"
#include "gmf/geometry/fpfh.hpp"
#include "gmf/geometry/kdtree.hpp"
#include "gmf/io/correspondence_file.hpp"
#include "gmf/io/ply.hpp"
#include "gmf/io/threedmatch.hpp"
#include "test_data.hpp"

namespace gmf::estimators {
namespace {

constexpr const char* kPair06 = "3dmatch_fragments_redkitchen/geotransformer_demo_pair_0_6";
constexpr const char* kGtLog = "3dmatch_fragments_redkitchen/benchmarks/3DMatch/gt.log";

// The gt.log entry (i, j): p_i = T p_j. Fails the test when the entry is missing.
io::GtLogEntry gt_log_entry(int i, int j) {
    const auto entries = io::read_gt_log(test::real_data(kGtLog));
    const auto it = std::find_if(entries.begin(), entries.end(),
                                 [&](const io::GtLogEntry& e) { return e.i == i && e.j == j; });
    if (it == entries.end()) {
        ADD_FAILURE() << "gt.log has no (" << i << ", " << j << ") entry";
        return {};
    }
    return *it;
}

double ms_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// How well T lays src onto tgt: the fraction of source points whose nearest target point is
// closer than tau, and the RMS of those distances (Open3D's fitness and inlier RMSE).
struct Fit {
    double fitness = 0.0;
    double rmse = 0.0;
};

Fit fit_of(const PointCloud& src, const geometry::KDTree3& tgt, const Eigen::Matrix4d& T,
           double tau) {
    std::size_t hits = 0;
    double sq = 0.0;
    for (const auto& p : src.points) {
        double d2 = 0.0;
        tgt.nearest(apply(T, p), &d2);
        if (d2 < tau * tau) {
            ++hits;
            sq += d2;
        }
    }
    Fit f;
    f.fitness = double(hits) / double(src.size());
    f.rmse = hits ? std::sqrt(sq / double(hits)) : 0.0;
    return f;
}

// The gt.log entry (0, 6) is the published ground truth of the pair, and it does align it.
TEST(RealRegistration, GtLogAlignsPair0And6) {
    const auto dir = test::real_data(kPair06);
    GMF_REQUIRE_DATA(dir);
    GMF_REQUIRE_DATA(test::real_data(kGtLog));
    const io::GtLogEntry entry = gt_log_entry(0, 6);
    EXPECT_EQ(entry.n, 60);
    const Eigen::Matrix4d T = entry.T;
    // GeoTransformer's gt.npy is the same matrix (SOURCES.md).
    EXPECT_LT((T - test::read_matrix4_txt((dir / "gt_T_0_6.txt").string())).cwiseAbs().maxCoeff(),
              1e-8);
    // Printed from float poses: orthonormal to ~1e-4 only (det 0.99990).
    EXPECT_TRUE(is_rigid(T, 1e-3));

    const PointCloud tgt = io::read_ply(dir / "cloud_bin_0.ply");
    const PointCloud src = io::read_ply(dir / "cloud_bin_6.ply");
    const geometry::KDTree3 tree(tgt.points);
    // p_0 = T p_6: 36% of bin 6 lies within 3 cm of bin 0 (the pair's overlap is 0.35); the
    // inverse direction aligns nothing (4%, less than the identity's 10%).
    const Fit right = fit_of(src, tree, T, 0.03);
    const Fit inverse = fit_of(src, tree, inverse_rigid(T), 0.03);
    std::cout << "[ gt.log 0-6 ] within 3 cm: " << 100.0 * right.fitness << "% (inverse "
              << 100.0 * inverse.fitness << "%)\n";
    EXPECT_GT(right.fitness, 0.25);
    EXPECT_LT(inverse.fitness, 0.10);
}

// MAC's real FPFH correspondences between fragments 24 and 59: 5,678 pairs, 3.7% inliers.
TEST(RealRegistration, RansacOnMacCorrespondences) {
    const auto dir = test::real_data("3dmatch_fragments_redkitchen/mac_fpfh_correspondences_24_59");
    GMF_REQUIRE_DATA(dir);
    const Correspondences c = io::read_correspondences(dir / "corr_data.txt");
    ASSERT_EQ(c.size(), 5678u);
    const Eigen::Matrix4d T_gt = test::read_matrix4_txt((dir / "GTmat.txt").string());
    const auto labels = correspondence::inlier_labels(c, T_gt, 0.10);
    ASSERT_EQ(std::count(labels.begin(), labels.end(), 1), 210);

    RANSACOptions o;  // spec defaults: 50k iterations, 10 cm, edge ratio 0.9
    o.seed = 0;
    const auto t0 = std::chrono::steady_clock::now();
    const RegistrationResult r = ransac(c, o);
    const double ms = ms_since(t0);
    ASSERT_TRUE(r.valid) << r.reason;
    const double re = test::rotation_error_deg(r.T_tgt_src, T_gt);
    const double te = test::translation_error_m(r.T_tgt_src, T_gt);
    std::size_t tp = 0;
    for (std::size_t i = 0; i < c.size(); ++i) tp += r.inlier_mask[i] && labels[i];
    std::cout << "[ MAC 24-59 ] 5678 correspondences, 3.7% inliers: RANSAC RE " << re << " deg, TE "
              << te * 100 << " cm, " << r.num_inliers << " inliers (" << tp << " true), "
              << r.iterations << " iterations, " << ms << " ms, " << omp_get_max_threads()
              << " threads\n";
    EXPECT_LT(re, 15.0);
    EXPECT_LT(te, 0.30);
    // Most of what RANSAC calls an inlier is one (precision), and it finds most true ones.
    EXPECT_GT(double(tp) / double(r.num_inliers), 0.7);
    EXPECT_GT(double(tp) / 210.0, 0.7);
    // 3.7% inliers: the adaptive bound (~1.4e5 samples at 0.999) is never reached.
    EXPECT_EQ(r.iterations, 50000);

    // The same set defeats one least-squares fit over everything (the "svd" baseline).
    const RegistrationResult all = svd_all(c);
    ASSERT_TRUE(all.valid) << all.reason;
    const bool svd_success = test::rotation_error_deg(all.T_tgt_src, T_gt) < 15.0 &&
                             test::translation_error_m(all.T_tgt_src, T_gt) < 0.30;
    EXPECT_FALSE(svd_success);
}

TEST(RealRegistration, FpfhNnRansacOnGeoTransformerPair0And6) {
    const auto dir = test::real_data(kPair06);
    GMF_REQUIRE_DATA(dir);
    GMF_REQUIRE_DATA(test::real_data(kGtLog));
    const PointCloud tgt_raw = io::read_ply(dir / "cloud_bin_0.ply");
    const PointCloud src_raw = io::read_ply(dir / "cloud_bin_6.ply");
    ASSERT_EQ(tgt_raw.size(), 18977u);
    ASSERT_EQ(src_raw.size(), 15953u);
    // spec §6 measures against gt.log (p_0 = T p_6: bin 6 is the source).
    const Eigen::Matrix4d T_gt = gt_log_entry(0, 6).T;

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
    // Voxel 5 cm keeps ~4-5k of the ~16-19k points; FPFH on a 35%-overlap pair gives a few
    // percent inliers (spec §1: ~7% on 3DMatch; 8.3% here).
    EXPECT_GT(src.cloud.size(), 3500u);
    EXPECT_LT(src.cloud.size(), 4500u);
    EXPECT_GT(ir, 0.04);
    EXPECT_LT(ir, 0.20);
    EXPECT_LT(re, 15.0);
    EXPECT_LT(te, 0.30);

    // ICP on the full clouds. It is judged by the geometry, not by gt.log: started from gt.log
    // itself, the same ICP converges to the same optimum as from RANSAC, 1.6 deg / 11 cm from
    // gt.log, and fits better (34% of the points within 2 cm against gt.log's 28%). The
    // redkitchen ground truth comes from the 7-Scenes camera poses and is a few cm off the best
    // rigid fit of the fused fragments (on the 1 cm-voxelised pair 0-7, ICP from gt.log moves
    // 2.3-2.6 deg / 12-16 cm and raises the 1 cm fit from 14% to 21%). So "TE got worse"
    // (3.9 -> 11.3 cm) was the test's yardstick, not an ICP bug: the transform direction, the
    // estimated target normals and the 5 cm threshold are right.
    ICPOptions io;
    io.max_correspondence_distance = 0.05;
    const RegistrationResult refined = icp_refine(src_raw, tgt_raw, r.T_tgt_src, io);
    ASSERT_TRUE(refined.valid) << refined.reason;
    const RegistrationResult from_gt = icp_refine(src_raw, tgt_raw, T_gt, io);
    ASSERT_TRUE(from_gt.valid) << from_gt.reason;
    const geometry::KDTree3 tree(tgt_raw.points);
    const Fit before = fit_of(src_raw, tree, r.T_tgt_src, 0.02);
    const Fit after = fit_of(src_raw, tree, refined.T_tgt_src, 0.02);
    const Fit at_gt = fit_of(src_raw, tree, T_gt, 0.02);
    const double re2 = test::rotation_error_deg(refined.T_tgt_src, T_gt);
    const double te2 = test::translation_error_m(refined.T_tgt_src, T_gt);
    const double re_opt = test::rotation_error_deg(refined.T_tgt_src, from_gt.T_tgt_src);
    const double te_opt = test::translation_error_m(refined.T_tgt_src, from_gt.T_tgt_src);
    std::cout << "[ 3DMatch 0-6 ] within 2 cm: RANSAC " << 100.0 * before.fitness << "%, ICP "
              << 100.0 * after.fitness << "%, gt.log " << 100.0 * at_gt.fitness
              << "%; ICP vs gt.log RE " << re2 << " deg TE " << 100.0 * te2
              << " cm; ICP vs ICP-from-gt.log RE " << re_opt << " deg TE " << 100.0 * te_opt
              << " cm\n";
    // ICP improves the fit of the RANSAC estimate, and beyond gt.log's.
    EXPECT_GT(after.fitness, before.fitness + 0.02);
    EXPECT_GT(after.fitness, at_gt.fitness);
    EXPECT_LT(after.rmse, before.rmse);
    // From either start it converges to the same optimum.
    EXPECT_LT(re_opt, 0.5);
    EXPECT_LT(te_opt, 0.03);
    // And that optimum is a success by spec §6 measured against gt.log.
    EXPECT_LT(re2, 5.0);
    EXPECT_LT(te2, 0.20);
}

}  // namespace
}  // namespace gmf::estimators
