// SPDX-License-Identifier: MIT
#include "gmf/estimators/svd.hpp"

#include <gtest/gtest.h>

#include "estimators/test_scene.hpp"
#include "gmf/core/error.hpp"
#include "gmf/estimators/ransac.hpp"

namespace gmf::estimators {
namespace {

// Correspondences shaped like FPFH matches between two partially overlapping fragments: the
// source fragment is the scene's x < 2 m part, the target fragment its x > 1 m part moved by T.
// `n_in` inliers pair overlap points (1 < x < 2) with their true image; the other source points
// are paired with random target-fragment points. Outliers are thus not centred on the truth: the
// target side of an outlier lies on average ~1 m further along x than T of its source, as in a
// real low-overlap pair. test::make_correspondences instead pairs outliers with T of random
// points of the whole scene: their mean matches T's and their cross-covariance only averages
// out, so whether one fit fails depends on the draw. The old version of this test used that set
// with seed 3, where svd_all lands at RE 2.5 deg / TE 11 cm: a success by spec §6 (seeds 4-7 fail).
Correspondences fragment_like(std::uint64_t seed, std::size_t n, std::size_t n_in,
                              const Eigen::Matrix4d& T) {
    Rng rng(seed);
    const PointCloud scene = test::make_scene(seed + 1000, 8 * n);
    std::vector<Eigen::Vector3d> src_part, overlap, tgt_part;
    for (const auto& p : scene.points) {
        if (p.x() < 2.0) src_part.push_back(p);
        if (p.x() > 1.0) tgt_part.push_back(apply(T, p));
        if (p.x() > 1.0 && p.x() < 2.0) overlap.push_back(p);
    }
    Correspondences c;
    for (std::size_t i = 0; i < n; ++i) {
        if (i < n_in) {
            const Eigen::Vector3d& p = overlap[rng.index(overlap.size())];
            c.src.push_back(p);
            c.tgt.push_back(apply(T, p));
        } else {
            c.src.push_back(src_part[rng.index(src_part.size())]);
            c.tgt.push_back(tgt_part[rng.index(tgt_part.size())]);
        }
    }
    return c;
}

bool spec_success(const Eigen::Matrix4d& T, const Eigen::Matrix4d& T_gt) {
    return test::rotation_error_deg(T, T_gt) < 15.0 && test::translation_error_m(T, T_gt) < 0.30;
}

TEST(SvdAll, ExactWithoutOutliersAndFailsWithThem) {
    Rng rng(1);
    const Eigen::Matrix4d T = test::random_rigid(rng, M_PI, 2.0);
    const RegistrationResult clean = svd_all(test::make_correspondences(2, 500, 500, T));
    ASSERT_TRUE(clean.valid) << clean.reason;
    EXPECT_LT((clean.T_tgt_src - T).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_EQ(clean.num_inliers, 500u);
    // 5% inliers between partially overlapping fragments: one least-squares fit over everything
    // fails by spec §6's measure for every seed, while RANSAC solves the same sets (so the
    // contamination is realistic, not hopeless).
    for (std::uint64_t seed = 3; seed < 8; ++seed) {
        const Correspondences c = fragment_like(seed, 1000, 50, T);
        const RegistrationResult dirty = svd_all(c);
        ASSERT_TRUE(dirty.valid) << dirty.reason;
        EXPECT_FALSE(spec_success(dirty.T_tgt_src, T))
            << "seed " << seed << ": RE " << test::rotation_error_deg(dirty.T_tgt_src, T)
            << " deg, TE " << test::translation_error_m(dirty.T_tgt_src, T) << " m";
        // The fit is pulled towards the outliers' offset, far beyond the 30 cm success bound.
        EXPECT_GT(test::translation_error_m(dirty.T_tgt_src, T), 0.5) << "seed " << seed;
        RANSACOptions o;
        o.seed = seed;
        const RegistrationResult robust = ransac(c, o);
        ASSERT_TRUE(robust.valid) << robust.reason;
        EXPECT_TRUE(spec_success(robust.T_tgt_src, T)) << "seed " << seed;
    }
}

TEST(SvdAll, DegenerateAndBadInput) {
    Correspondences two = test::two_correspondences();
    const RegistrationResult r = svd_all(two);
    EXPECT_FALSE(r.valid);
    EXPECT_NE(r.reason.find("need at least 3"), std::string::npos) << r.reason;
    EXPECT_THROW(svd_all(two, 0.0), InvalidArgument);
    two.tgt.pop_back();
    EXPECT_THROW(svd_all(two), InvalidArgument);
}

}  // namespace
}  // namespace gmf::estimators
