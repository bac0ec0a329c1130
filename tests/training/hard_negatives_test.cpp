// SPDX-License-Identifier: MIT
// Hard negatives (training/hard_negatives.hpp): a planted consistent set of false matches is
// found, a weak one is not, the answer ignores a rigid motion of the source, and the weighted BCE
// and the batch carry them.
#include "gmf/training/hard_negatives.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "estimators/test_scene.hpp"
#include "gmf/core/error.hpp"
#include "gmf/correspondence/labels.hpp"
#include "gmf/training/batch.hpp"
#include "gmf/training/losses.hpp"

namespace gmf::training {
namespace {

// 40 inliers of T_gt, then `n_false` correspondences consistent with another motion (a quarter
// turn about z and a shift: a room's symmetry), then random outliers; 300 in all.
struct PlantedSet {
    Correspondences c;
    Eigen::Matrix4d T_gt;
    std::size_t n_false;
};

PlantedSet planted(std::size_t n_false, std::uint64_t seed = 3) {
    Rng rng(seed);
    PlantedSet s;
    s.T_gt = gmf::test::random_rigid(rng, M_PI, 1.0);
    Eigen::Matrix4d wrong = Eigen::Matrix4d::Identity();
    wrong.topLeftCorner<3, 3>() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).matrix();
    wrong.topRightCorner<3, 1>() = Eigen::Vector3d(0.8, -0.4, 0.1);
    wrong = s.T_gt * wrong;  // wrong maps source points elsewhere in the target
    const PointCloud scene = gmf::test::make_scene(seed + 1, 700);
    for (std::size_t i = 0; i < 300; ++i) {
        const Eigen::Vector3d p = scene.points[i];
        Eigen::Vector3d q;
        if (i < 40) {
            q = gmf::apply(s.T_gt, p);
        } else if (i < 40 + n_false) {
            q = gmf::apply(wrong, p);
        } else {
            q = gmf::apply(s.T_gt, scene.points[300 + rng.index(400)]);
        }
        s.c.src.push_back(p);
        s.c.tgt.push_back(q);
    }
    s.n_false = n_false;
    return s;
}

TEST(HardNegatives, AConsistentFalseSetIsMarkedAndNothingElse) {
    const PlantedSet s = planted(30);
    const HardNegatives h = hard_negatives(s.c, s.T_gt);
    // The 40 planted inliers and a random one or two that happen to fit T_gt.
    EXPECT_GE(h.true_inliers, 40u);
    EXPECT_LE(h.true_inliers, 42u);
    EXPECT_GE(h.wrong_inliers, 30u);
    const std::vector<std::uint8_t> truth = correspondence::inlier_labels(s.c, s.T_gt, 0.10);
    std::size_t in_false = 0, in_true = 0;
    for (std::size_t i = 0; i < s.c.size(); ++i) {
        if (truth[i]) in_true += h.mask[i];
        else if (i >= 40 && i < 70) in_false += h.mask[i];
    }
    EXPECT_EQ(in_true, 0u);    // a ground-truth inlier is never a hard negative
    EXPECT_EQ(in_false, 30u);  // the planted set, all of it
    EXPECT_LE(h.count, 35u);   // and at most a few random outliers it happens to fit
    EXPECT_EQ(h.count, std::size_t(std::count(h.mask.begin(), h.mask.end(), 1)));
}

TEST(HardNegatives, AWeakFalseSetDoesNotCompete) {
    // 8 consistent false matches against 40 inliers: below half the true count, so none marked.
    const PlantedSet s = planted(8);
    const HardNegatives h = hard_negatives(s.c, s.T_gt);
    EXPECT_EQ(h.count, 0u);
    EXPECT_EQ(h.wrong_inliers, 0u);
    EXPECT_EQ(std::count(h.mask.begin(), h.mask.end(), 1), 0);
}

TEST(HardNegatives, ARigidMotionOfTheSourceChangesNothing) {
    const PlantedSet s = planted(30);
    Rng rng(9);
    const Eigen::Matrix4d M = gmf::test::random_rigid(rng, M_PI, 2.0);
    Correspondences moved = s.c;
    for (auto& p : moved.src) p = gmf::apply(M, p);
    const HardNegatives a = hard_negatives(s.c, s.T_gt);
    const HardNegatives b = hard_negatives(moved, s.T_gt * M.inverse());
    EXPECT_EQ(a.mask, b.mask);
}

// The hard AUC ranks the true inliers against the planted false set only: scores that put that
// set first give 0 however the random outliers are scored, and the reverse gives 1.
TEST(HardNegatives, HardAUCSeesOnlyTheTruthAndTheFalseSet) {
    const PlantedSet s = planted(30);
    const HardNegatives h = hard_negatives(s.c, s.T_gt);
    const std::vector<std::uint8_t> truth = correspondence::inlier_labels(s.c, s.T_gt, 0.10);
    std::vector<double> prefers_false(s.c.size()), prefers_truth(s.c.size());
    for (std::size_t i = 0; i < s.c.size(); ++i) {
        const double random_outlier = double(i % 7) / 7.0;  // anywhere: they are left out
        prefers_false[i] = truth[i] ? 0.5 : h.mask[i] ? 0.9 : random_outlier;
        prefers_truth[i] = truth[i] ? 0.5 : h.mask[i] ? 0.1 : random_outlier;
    }
    EXPECT_EQ(hard_auc(prefers_false, truth, h), 0.0);
    EXPECT_EQ(hard_auc(prefers_truth, truth, h), 1.0);
    EXPECT_TRUE(std::isnan(hard_auc(prefers_truth, truth, hard_negatives(planted(0).c, s.T_gt))));
    prefers_truth.pop_back();
    EXPECT_THROW(hard_auc(prefers_truth, truth, h), InvalidArgument);
}

TEST(HardNegatives, BadOptionsAreNamed) {
    const PlantedSet s = planted(30);
    HardNegativeOptions o;
    o.max_rotation_deg = -1;
    try {
        hard_negatives(s.c, s.T_gt, o);
        FAIL() << "no throw";
    } catch (const InvalidArgument& e) {
        EXPECT_NE(std::string(e.what()).find("max_rotation_deg"), std::string::npos) << e.what();
    }
}

TEST(HardNegatives, WeightedBCEAndTheBatchCarryThem) {
    torch::manual_seed(0);
    const torch::Tensor logits = torch::randn({2, 5});
    const torch::Tensor labels = (torch::rand({2, 5}) > 0.5).to(torch::kFloat32);
    // Weights of one are the plain BCE, in both forms.
    const torch::Tensor ones = torch::ones({2, 5});
    EXPECT_NEAR(classification_loss(logits, labels, false, ones).item<double>(),
                classification_loss(logits, labels).item<double>(), 1e-7);
    EXPECT_NEAR(classification_loss(logits, labels, true, ones).item<double>(),
                classification_loss(logits, labels, true).item<double>(), 1e-7);
    // A weight of 3 on one entry: the mean over all entries with that term three times.
    torch::Tensor w = ones.clone();
    w[0][1] = 3;
    const torch::Tensor per =
        torch::binary_cross_entropy_with_logits(logits, labels, {}, {}, at::Reduction::None);
    const double expected = ((per.sum() + 2 * per[0][1]) / 10).item<double>();
    EXPECT_NEAR(classification_loss(logits, labels, false, w).item<double>(), expected, 1e-6);

    // The batch: one pair of the planted set, no augmentation, all 300 rows.
    const PlantedSet s = planted(30);
    PairSample pair;
    pair.correspondences = s.c;
    pair.T_gt = s.T_gt;
    AugmentOptions no;
    no.enabled = false;
    Rng rng(1);
    TrainingBatch batch = make_batch({&pair}, 300, no, 0.10, rng);
    EXPECT_EQ(attach_hard_negatives(&batch, {}), 1u);
    ASSERT_EQ(batch.hard_negatives.sizes(), (std::vector<int64_t>{1, 300}));
    EXPECT_EQ(batch.hard_negatives.slice(1, 40, 70).sum().item<double>(), 30.0);
    EXPECT_EQ((batch.hard_negatives * batch.labels).sum().item<double>(), 0.0);
    // compute_losses needs them once the weight is on.
    LossWeights lw = LossWeights::for_model("pointcn");
    lw.hard_negative = 4;
    models::BackboneOutput out;
    out.logits = torch::zeros({1, 300});
    EXPECT_THROW(compute_losses(out, {}, batch.input, batch.labels, lw, "pointcn"),
                 InvalidArgument);
    const LossTerms t = compute_losses(out, {}, batch.input, batch.labels, lw, "pointcn", {}, {},
                                       batch.hard_negatives);
    // Zero logits: every entry's BCE is log 2; 30 of 300 entries weigh 5.
    EXPECT_NEAR(t.classification, std::log(2.0) * (270 + 5 * 30) / 300, 1e-6);
}

}  // namespace
}  // namespace gmf::training
