// SPDX-License-Identifier: MIT
#include "gmf/training/learned_estimator.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "gmf/core/error.hpp"
#include "gmf/training/trainer.hpp"
#include "test_data.hpp"
#include "training_fixtures.hpp"

namespace gmf::training {
namespace {

using ::testing::HasSubstr;

TEST(LearnedEstimator, ATrainedCheckpointRegistersCorrespondences) {
    const auto dir = test::scratch_dir();
    const auto train = fixtures::synthetic_pairs(8, 96, 0.5, 21);
    TrainOptions o = fixtures::tiny_options("pointcn", dir);
    o.epochs = 3;
    const TrainResult r = train_on(o, train, fixtures::synthetic_pairs(2, 96, 0.5, 22));

    LearnedEstimatorOptions eo;
    eo.model = "pointcn";
    eo.weights = r.best;
    eo.threads = 1;
    const CorrespondenceEstimator estimate = make_learned_estimator(eo);
    const auto test_pairs = fixtures::synthetic_pairs(3, 200, 0.5, 23);
    for (const auto& p : test_pairs) {
        const estimators::RegistrationResult res = estimate(p.correspondences);
        ASSERT_EQ(res.inlier_mask.size(), p.correspondences.size());
        if (!res.valid) {
            EXPECT_FALSE(res.reason.empty());
            continue;
        }
        const Eigen::Matrix3d R = res.T_tgt_src.topLeftCorner<3, 3>();
        EXPECT_NEAR(R.determinant(), 1.0, 1e-5);
        std::size_t n = 0;
        for (auto m : res.inlier_mask) n += m;
        EXPECT_EQ(n, res.num_inliers);
    }
    // Too few correspondences: no transform, with the reason; not an exception.
    Correspondences two;
    two.src = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 0, 0)};
    two.tgt = two.src;
    const auto small = estimate(two);
    EXPECT_FALSE(small.valid);
    EXPECT_THAT(small.reason, HasSubstr("needs 3"));
}

TEST(LearnedEstimator, BadOptionsAreClearErrors) {
    const auto dir = test::scratch_dir();
    LearnedEstimatorOptions eo;
    eo.model = "pointcn";
    try {
        make_learned_estimator(eo);
        FAIL() << "no error";
    } catch (const InvalidArgument& e) {
        EXPECT_THAT(e.what(), HasSubstr("needs --weights"));
    }
    eo.weights = dir / "absent.pt";
    EXPECT_THROW(make_learned_estimator(eo), IoError);
    eo.model = "ransac";
    try {
        make_learned_estimator(eo);
        FAIL() << "no error";
    } catch (const InvalidArgument& e) {
        EXPECT_THAT(e.what(), HasSubstr("unknown backbone 'ransac'"));
    }
    const auto names = learned_method_names();
    EXPECT_THAT(names, ::testing::IsSupersetOf({"pointdsc", "pointcn", "3dregnet"}));
}

}  // namespace
}  // namespace gmf::training
