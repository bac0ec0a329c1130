// SPDX-License-Identifier: MIT
// The losses of spec §5 against hand-computed values, and the weights that select them.
#include "gmf/training/losses.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "gmf/core/error.hpp"

namespace gmf::training {
namespace {

using ::testing::HasSubstr;

double bce_term(double logit, double y) {
    const double p = 1.0 / (1.0 + std::exp(-logit));
    return -(y * std::log(p) + (1 - y) * std::log(1 - p));
}

TEST(Losses, ClassificationPlainAndBalanced) {
    const torch::Tensor logits = torch::tensor({2.0f, -1.0f, 0.5f, -3.0f}).view({1, 4});
    const torch::Tensor labels = torch::tensor({1.0f, 0.0f, 0.0f, 0.0f}).view({1, 4});
    const double l0 = bce_term(2, 1), l1 = bce_term(-1, 0), l2 = bce_term(0.5, 0),
                 l3 = bce_term(-3, 0);
    EXPECT_NEAR(classification_loss(logits, labels).item<double>(), (l0 + l1 + l2 + l3) / 4,
                1e-6);
    // Balanced: ½·mean over the one inlier + ½·mean over the three outliers.
    EXPECT_NEAR(classification_loss(logits, labels, true).item<double>(),
                0.5 * l0 + 0.5 * (l1 + l2 + l3) / 3, 1e-6);
}

TEST(Losses, SpectralMatchingIsTheMSEAgainstBothInliers) {
    const torch::Tensor labels = torch::tensor({1.0f, 1.0f, 0.0f}).view({1, 3});
    // Target: 1 at (0,1) and (1,0) only (zero diagonal).
    torch::Tensor M = torch::zeros({1, 3, 3});
    EXPECT_NEAR(spectral_matching_loss(M, labels).item<double>(), 2.0 / 9.0, 1e-7);
    M[0][0][1] = 1;
    M[0][1][0] = 1;
    EXPECT_EQ(spectral_matching_loss(M, labels).item<double>(), 0.0);
    M[0][2][0] = 0.5;  // an outlier pair scored 0.5: (0.5)² / 9
    EXPECT_NEAR(spectral_matching_loss(M, labels).item<double>(), 0.25 / 9.0, 1e-7);
}

TEST(Losses, TransformationAndRegressionLossesUseTheInliersOnly) {
    const torch::Tensor src = torch::rand({2, 5, 3});
    torch::Tensor tgt = src + 0.0;
    tgt[0][4] += 7.0;  // an outlier far away
    torch::Tensor labels = torch::ones({2, 5});
    labels[0][4] = 0;
    labels[1].zero_();  // a set without inliers contributes 0
    torch::Tensor T = torch::eye(4).repeat({2, 1, 1});
    EXPECT_NEAR(transformation_loss(T, src, tgt, labels).item<double>(), 0.0, 1e-12);
    T[0][0][3] = 0.3;  // translate by 0.3 m along x: every inlier is 0.3 m off
    T[1][0][3] = 0.3;
    EXPECT_NEAR(transformation_loss(T, src, tgt, labels).item<double>(), 0.09 / 2, 1e-6);
    EXPECT_NEAR(regression_loss(T, src, tgt, labels).item<double>(), 0.3 / 2, 1e-6);
}

TEST(Losses, WeightsSelectTheTerms) {
    torch::manual_seed(3);
    models::BackboneInput in = models::BackboneInput::from_points(torch::rand({1, 6, 3}),
                                                                  torch::rand({1, 6, 3}));
    models::BackboneOutput out;
    out.logits = torch::randn({1, 6});
    out.similarity = torch::rand({1, 6, 6});
    const torch::Tensor labels = torch::tensor({1.f, 1.f, 0.f, 1.f, 0.f, 0.f}).view({1, 6});
    const torch::Tensor T = torch::eye(4).unsqueeze(0);
    const double bce = classification_loss(out.logits, labels).item<double>();
    const double sm = spectral_matching_loss(out.similarity, labels).item<double>();
    const double tl = transformation_loss(T, in.src, in.tgt, labels).item<double>();

    LossWeights w;  // BCE + SM (PointDSC)
    LossTerms t = compute_losses(out, {}, in, labels, w, "pointdsc");
    EXPECT_NEAR(t.total.item<double>(), bce + sm, 1e-6);
    EXPECT_TRUE(std::isnan(t.transformation));

    w.spectral_matching = 0;  // BCE
    t = compute_losses(out, {}, in, labels, w, "pointdsc");
    EXPECT_NEAR(t.total.item<double>(), bce, 1e-6);
    EXPECT_TRUE(std::isnan(t.spectral_matching));

    w.transformation = 2;  // BCE + T
    t = compute_losses(out, T, in, labels, w, "pointdsc");
    EXPECT_NEAR(t.total.item<double>(), bce + 2 * tl, 1e-6);
    EXPECT_NEAR(t.transformation, tl, 1e-6);

    w.spectral_matching = 0.5;  // BCE + SM + T
    t = compute_losses(out, T, in, labels, w, "pointdsc");
    EXPECT_NEAR(t.total.item<double>(), bce + 0.5 * sm + 2 * tl, 1e-6);

    // A term whose input the backbone does not give is a clear error.
    out.similarity = torch::Tensor();
    try {
        compute_losses(out, T, in, labels, w, "pointcn");
        FAIL() << "no error";
    } catch (const InvalidArgument& e) {
        EXPECT_THAT(e.what(), HasSubstr("'pointcn'"));
        EXPECT_THAT(e.what(), HasSubstr("--w-sm 0"));
    }
    w = LossWeights();
    w.spectral_matching = 0;
    w.regression = 1;
    EXPECT_THROW(compute_losses(out, T, in, labels, w, "pointcn"), InvalidArgument);
}

// DGR's Procrustes loss on hand-made poses: a 0.3 rad rotation about z plus a (0.3, 0.4, 0) m
// offset costs 0.3 + 0.5; a set at or under the weight-sum limit (10) is left out.
TEST(Losses, ProcrustesLossIsRotationAnglePlusTranslationOverSupportedSets) {
    const double a = 0.3;
    torch::Tensor T = torch::eye(4, torch::kFloat64).repeat({3, 1, 1});
    T[0][0][0] = std::cos(a);
    T[0][0][1] = -std::sin(a);
    T[0][1][0] = std::sin(a);
    T[0][1][1] = std::cos(a);
    T[0][0][3] = 0.3;
    T[0][1][3] = 0.4;
    T[2][0][3] = 7.0;  // a wild set with too little weight: must not count
    const torch::Tensor T_gt = torch::eye(4, torch::kFloat64).repeat({3, 1, 1});
    const torch::Tensor ws = torch::tensor({50.0, 11.0, 10.0}, torch::kFloat64);
    // Set 1 is exact: its angle is acos(0.999999) = 1.41e-3 rad (the reference's clamp).
    const double exact = std::acos(0.999999);
    EXPECT_NEAR(procrustes_loss(T, T_gt, ws).item<double>(), (a + 0.5 + exact) / 2, 1e-9);
    EXPECT_NEAR(procrustes_loss(T, T_gt, ws, 2.0).item<double>(), (a + 1.0 + exact) / 2, 1e-9);
    EXPECT_EQ(procrustes_loss(T, T_gt, torch::zeros({3}, torch::kFloat64)).item<double>(), 0.0);

    // Through compute_losses it is dgr's transformation term, and it needs T_gt.
    models::BackboneInput in = models::BackboneInput::from_points(torch::rand({3, 40, 3}),
                                                                  torch::rand({3, 40, 3}));
    models::BackboneOutput out;
    out.logits = torch::full({3, 40}, 10.0);  // w ≈ 1: Σw ≈ 40 > 10 for every set
    const torch::Tensor labels = torch::ones({3, 40});
    LossWeights w = LossWeights::for_model("dgr");
    EXPECT_EQ(w.transformation, 1.0);
    w.classification = 0;
    const torch::Tensor sums = torch::sigmoid(out.logits).sum(1);
    const LossTerms t = compute_losses(out, T.to(torch::kFloat32), in, labels, w, "dgr",
                                       T_gt.to(torch::kFloat32), sums);
    EXPECT_NEAR(t.transformation, (a + 0.5 + 7.0 + 2 * exact) / 3, 1e-5);
    // Only the sets whose weight sum passes count (set 2 here).
    const LossTerms one = compute_losses(out, T.to(torch::kFloat32), in, labels, w, "dgr",
                                         T_gt.to(torch::kFloat32),
                                         torch::tensor({0.0f, 0.0f, 40.0f}));
    EXPECT_NEAR(one.transformation, 7.0 + exact, 1e-5);
    EXPECT_THROW(compute_losses(out, T.to(torch::kFloat32), in, labels, w, "dgr"),
                 InvalidArgument);
    EXPECT_THROW(compute_losses(out, T.to(torch::kFloat32), in, labels, w, "dgr",
                                T_gt.to(torch::kFloat32)),
                 InvalidArgument);
}

TEST(LossWeights, ModelDefaultsAndValidation) {
    const LossWeights dsc = LossWeights::for_model("pointdsc");
    EXPECT_EQ(dsc.classification, 1.0);
    EXPECT_EQ(dsc.spectral_matching, 1.0);
    EXPECT_EQ(dsc.transformation, 0.0);
    const LossWeights cn = LossWeights::for_model("pointcn");  // BCE only
    EXPECT_EQ(cn.spectral_matching, 0.0);
    EXPECT_EQ(cn.regression, 0.0);
    const LossWeights reg = LossWeights::for_model("3dregnet");
    EXPECT_GT(reg.regression, 0.0);
    EXPECT_TRUE(reg.balanced_classification);

    LossWeights bad;
    bad.transformation = -1;
    EXPECT_THROW(bad.validate(), InvalidArgument);
    LossWeights none;
    none.classification = none.spectral_matching = 0;
    EXPECT_THROW(none.validate(), InvalidArgument);
}

}  // namespace
}  // namespace gmf::training
