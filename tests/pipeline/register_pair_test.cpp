// SPDX-License-Identifier: MIT
#include "gmf/pipeline/register_pair.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "gmf/core/error.hpp"
#include "gmf/core/rng.hpp"
#include "gmf/core/transform.hpp"
#include "gmf/evaluation/metrics.hpp"

namespace {

// Points on the inside of a 4 x 3 x 2.5 m room with three boxes of different sizes: enough
// asymmetric structure for FPFH, like a small indoor fragment.
gmf::PointCloud room(gmf::Rng& rng, int n) {
    struct Box {
        Eigen::Vector3d lo, hi;
    };
    const Box boxes[] = {{{0, 0, 0}, {4, 3, 2.5}},
                         {{0.3, 0.4, 0}, {1.1, 1.0, 0.9}},
                         {{2.5, 1.8, 0}, {3.4, 2.9, 1.6}},
                         {{1.8, 0.2, 0}, {2.1, 0.5, 0.4}}};
    gmf::PointCloud c;
    for (int k = 0; k < n; ++k) {
        const Box& b = boxes[rng.index(4)];
        Eigen::Vector3d p;
        for (int a = 0; a < 3; ++a) p[a] = rng.uniform(b.lo[a], b.hi[a]);
        const int axis = int(rng.index(3));
        p[axis] = rng.uniform() < 0.5 ? b.lo[axis] : b.hi[axis];
        c.points.push_back(p + Eigen::Vector3d(rng.normal(0, 0.003), rng.normal(0, 0.003),
                                               rng.normal(0, 0.003)));
    }
    return c;
}

}  // namespace

TEST(RegisterPair, RansacRecoversAKnownMotion) {
    gmf::Rng rng(5);
    const gmf::PointCloud tgt = room(rng, 60000);
    const Eigen::Matrix4d T_src_tgt = gmf::make_transform(
        Eigen::AngleAxisd(0.8, Eigen::Vector3d(0.2, 1, 0.3).normalized()).matrix(),
        Eigen::Vector3d(0.4, -0.7, 0.2));
    gmf::PointCloud src = gmf::transformed(room(rng, 60000), T_src_tgt);
    gmf::pipeline::RegisterOptions o;
    o.ransac.max_iterations = 20000;
    const auto reg = gmf::pipeline::register_clouds(src, tgt, o);
    ASSERT_TRUE(reg.result.valid) << reg.result.reason;
    const Eigen::Matrix4d gt = gmf::inverse_rigid(T_src_tgt);
    EXPECT_LT(gmf::evaluation::rotation_error_deg(reg.result.T_tgt_src.topLeftCorner<3, 3>(),
                                                  gt.topLeftCorner<3, 3>()),
              5.0);
    EXPECT_LT((reg.result.T_tgt_src.topRightCorner<3, 1>() - gt.topRightCorner<3, 1>()).norm(),
              0.10);
    EXPECT_EQ(reg.result.inlier_mask.size(), reg.correspondences.size());
    EXPECT_GT(reg.descriptor_ms, 0.0);
}

TEST(RegisterPair, SeedMakesItDeterministic) {
    gmf::Rng rng(9);
    const gmf::PointCloud tgt = room(rng, 30000);
    const gmf::PointCloud src = gmf::transformed(
        room(rng, 30000),
        gmf::make_transform(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()).matrix(),
                            Eigen::Vector3d(0.1, 0.2, 0)));
    gmf::pipeline::RegisterOptions o;
    o.ransac.max_iterations = 2000;
    o.max_correspondences = 500;
    o.seed = 3;
    const auto a = gmf::pipeline::register_clouds(src, tgt, o);
    const auto b = gmf::pipeline::register_clouds(src, tgt, o);
    EXPECT_EQ(a.result.T_tgt_src, b.result.T_tgt_src);
    EXPECT_EQ(a.result.inlier_mask, b.result.inlier_mask);
    EXPECT_EQ(a.correspondences.size(), 500u);
}

TEST(RegisterPair, UnknownMethodIsAnError) {
    gmf::pipeline::RegisterOptions o;
    o.method = "magic";
    try {
        o.validate();
        FAIL();
    } catch (const gmf::InvalidArgument& e) {
        EXPECT_NE(std::string(e.what()).find("ransac, sc2pcr, fgr, svd"), std::string::npos) << e.what();
    }
}

TEST(RegisterPair, EveryMethodRunsOnCleanCorrespondences) {
    gmf::Rng rng(2);
    gmf::Correspondences c;
    const Eigen::Matrix4d T = gmf::make_transform(
        Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitX()).matrix(), Eigen::Vector3d(1, 0, 0));
    for (int i = 0; i < 300; ++i) {
        const Eigen::Vector3d p(rng.uniform(0, 3), rng.uniform(0, 3), rng.uniform(0, 3));
        c.src.push_back(p);
        c.tgt.push_back(gmf::apply(T, p));
    }
    for (const auto& m : gmf::pipeline::method_names()) {
        gmf::pipeline::RegisterOptions o;
        o.method = m;
        const auto r = gmf::pipeline::estimate_transform(c, o);
        ASSERT_TRUE(r.valid) << m << ": " << r.reason;
        EXPECT_LT((r.T_tgt_src - T).cwiseAbs().maxCoeff(), 1e-3) << m;
    }
}
