// SPDX-License-Identifier: MIT
#include "gmf/training/learned_estimator.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/SVD>

#include "gmf/core/error.hpp"
#include "gmf/models/backbones/regnet3d.hpp"
#include "gmf/training/checkpoint.hpp"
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

// 3dregnet's two solvers: "regression" returns its regression head's pose, "svd" the weighted
// Procrustes of its classifier's relu(tanh(logit)) weights, recomputed here with Eigen alone.
TEST(LearnedEstimator, RegNet3DSolverChoosesRegressionOrWeightedSVD) {
    const auto dir = test::scratch_dir();
    TrainOptions o = fixtures::tiny_options("3dregnet", dir);
    o.epochs = 2;
    const TrainResult r = train_on(o, fixtures::synthetic_pairs(8, 96, 0.5, 31),
                                   fixtures::synthetic_pairs(2, 96, 0.5, 32));
    LearnedEstimatorOptions eo;
    eo.model = "3dregnet";
    eo.weights = r.best;
    eo.threads = 1;
    const auto regression = make_learned_estimator(eo);
    eo.regnet3d_solver = "svd";
    const auto svd = make_learned_estimator(eo);
    const Correspondences c = fixtures::synthetic_pairs(1, 200, 0.5, 33)[0].correspondences;

    // The network's logits and regressed pose, straight from the module.
    const auto backbone = load_backbone("3dregnet", r.best);
    backbone->module().eval();
    torch::NoGradGuard no_grad;
    const auto out = backbone->forward(models::BackboneInput::from_correspondences(c, torch::kCPU));
    const torch::Tensor w = models::inlier_weights(out.logits)[0].to(torch::kFloat64).contiguous();
    const double* wp = w.data_ptr<double>();
    double sum = 0;
    Eigen::Vector3d mp = Eigen::Vector3d::Zero(), mq = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < c.size(); ++i) {
        sum += wp[i];
        mp += wp[i] * c.src[i];
        mq += wp[i] * c.tgt[i];
    }
    ASSERT_GT(sum, 0.0) << "the tiny model gives no correspondence a positive weight";
    mp /= sum;
    mq /= sum;
    Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
    for (std::size_t i = 0; i < c.size(); ++i) {
        H += wp[i] * (c.src[i] - mp) * (c.tgt[i] - mq).transpose();
    }
    const Eigen::JacobiSVD<Eigen::Matrix3d> s(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
    D(2, 2) = (s.matrixV() * s.matrixU().transpose()).determinant() < 0 ? -1 : 1;
    const Eigen::Matrix3d R = s.matrixV() * D * s.matrixU().transpose();
    const Eigen::Vector3d t = mq - R * mp;

    const estimators::RegistrationResult rs = svd(c);
    ASSERT_TRUE(rs.valid) << rs.reason;
    EXPECT_LT((rs.T_tgt_src.topLeftCorner<3, 3>() - R).cwiseAbs().maxCoeff(), 1e-4);
    EXPECT_LT((rs.T_tgt_src.topRightCorner<3, 1>() - t).cwiseAbs().maxCoeff(), 1e-4);

    const torch::Tensor Tr = out.T_regressed[0].to(torch::kFloat64).contiguous();
    const estimators::RegistrationResult rr = regression(c);
    for (int i = 0; i < 4; ++i) {
        for (int j = 0; j < 4; ++j) {
            EXPECT_NEAR(rr.T_tgt_src(i, j), Tr[i][j].item<double>(), 1e-5) << i << "," << j;
        }
    }
    EXPECT_GT((rr.T_tgt_src - rs.T_tgt_src).cwiseAbs().maxCoeff(), 1e-3);

    eo.regnet3d_solver = "ransac";
    try {
        make_learned_estimator(eo);
        FAIL() << "no error";
    } catch (const InvalidArgument& e) {
        EXPECT_THAT(e.what(), HasSubstr("must be regression or svd"));
    }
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
