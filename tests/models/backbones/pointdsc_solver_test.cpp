// SPDX-License-Identifier: MIT
// The PointDSC solver stages and the tensor geometry on inputs with known answers (no fixture).
#include "gmf/models/backbones/pointdsc_solver.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "gmf/core/error.hpp"
#include "gmf/models/nn/geometry.hpp"

namespace gmf::models {
namespace {

// Rotation about a unit axis by `angle` rad (Rodrigues), float32 [3, 3].
torch::Tensor rotation(std::vector<double> axis, double angle) {
    const double n = std::sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]);
    for (double& a : axis) a /= n;
    const torch::Tensor k =
        torch::tensor({0.0, -axis[2], axis[1], axis[2], 0.0, -axis[0], -axis[1], axis[0], 0.0},
                      torch::kFloat64)
            .view({3, 3});
    const torch::Tensor R =
        torch::eye(3, torch::kFloat64) + std::sin(angle) * k + (1 - std::cos(angle)) * k.matmul(k);
    return R.to(torch::kFloat32);
}

torch::Tensor rigid(const torch::Tensor& R, const torch::Tensor& t) {
    torch::Tensor T = torch::eye(4);
    T.narrow(0, 0, 3).narrow(1, 0, 3).copy_(R);
    T.narrow(0, 0, 3).select(1, 3).copy_(t);
    return T;
}

double max_abs(const torch::Tensor& a, const torch::Tensor& b) {
    return (a - b).abs().max().item<double>();
}

TEST(TensorGeometry, WeightedProcrustesRecoversRigidTransforms) {
    torch::manual_seed(0);
    const torch::Tensor R0 = rotation({1, 2, 3}, 2.5);
    const torch::Tensor R1 = rotation({0, 0, 1}, -0.3);
    const torch::Tensor t0 = torch::tensor({0.5f, -1.0f, 2.0f});
    const torch::Tensor t1 = torch::tensor({-3.0f, 0.2f, 0.1f});
    const torch::Tensor a = torch::rand({2, 40, 3}) * 3;
    const torch::Tensor b = torch::stack({a[0].matmul(R0.t()) + t0, a[1].matmul(R1.t()) + t1});
    // Large weights make the reference's +1e-6 in the centroid denominators negligible.
    const torch::Tensor w = torch::rand({2, 40}) * 100 + 1;
    const torch::Tensor T = weighted_procrustes(a, b, w);
    EXPECT_LT(max_abs(T[0], rigid(R0, t0)), 2e-5);
    EXPECT_LT(max_abs(T[1], rigid(R1, t1)), 2e-5);

    // A mirrored target: the best proper rotation, det +1 (the D = diag(1, 1, det) fix).
    const torch::Tensor mirrored = a * torch::tensor({1.0f, 1.0f, -1.0f});
    const torch::Tensor Tm = weighted_procrustes(a, mirrored, w);
    const torch::Tensor dets = torch::det(Tm.narrow(1, 0, 3).narrow(2, 0, 3));
    EXPECT_NEAR(dets[0].item<float>(), 1.0f, 1e-5);
    EXPECT_NEAR(dets[1].item<float>(), 1.0f, 1e-5);
}

TEST(TensorGeometry, SpatialCompatibilityMatchesTheFormula) {
    // src pair 1.0 m apart, tgt pair 1.05 m apart: β = 1 − 0.05²/0.1² = 0.75; a third target
    // point moved 0.2 m: β = 0 with the others (clamped) while src/tgt distances differ by 0.2.
    const torch::Tensor src =
        torch::tensor({0.0f, 0.0f, 0.0f, 1.0f, 0.0f, 0.0f, 0.0f, 1.0f, 0.0f}).view({1, 3, 3});
    const torch::Tensor tgt =
        torch::tensor({0.0f, 0.0f, 0.0f, 1.05f, 0.0f, 0.0f, 0.0f, 1.2f, 0.0f}).view({1, 3, 3});
    const torch::Tensor beta = spatial_compatibility(pairwise_distance(src), pairwise_distance(tgt),
                                                     torch::tensor({0.1f}));
    EXPECT_NEAR(beta[0][0][1].item<float>(), 0.75f, 1e-5);
    EXPECT_NEAR(beta[0][1][0].item<float>(), 0.75f, 1e-5);
    EXPECT_EQ(beta[0][0][2].item<float>(), 0.0f);
    for (int i = 0; i < 3; ++i) EXPECT_EQ(beta[0][i][i].item<float>(), 1.0f);

    // A rigid motion keeps every pair compatible.
    torch::manual_seed(1);
    const torch::Tensor p = torch::rand({1, 30, 3}) * 3;
    const torch::Tensor q = p.matmul(rotation({1, 1, 0}, 1.0).t()) + 0.5;
    const torch::Tensor rigid_beta =
        spatial_compatibility(pairwise_distance(p), pairwise_distance(q), torch::tensor({0.1f}));
    EXPECT_GT(rigid_beta.min().item<float>(), 0.999f);
}

TEST(TensorGeometry, TransformPointsAppliesRThenT) {
    const torch::Tensor R = rotation({0, 0, 1}, M_PI / 2);
    const torch::Tensor T = rigid(R, torch::tensor({1.0f, 2.0f, 3.0f})).unsqueeze(0);
    const torch::Tensor p = torch::tensor({1.0f, 0.0f, 0.0f}).view({1, 1, 3});
    EXPECT_LT(max_abs(transform_points(T, p), torch::tensor({1.0f, 3.0f, 3.0f}).view({1, 1, 3})),
              1e-6);
}

TEST(PointDSCSolver, PickSeedsSuppressesWeakerNeighboursAndRanksScores) {
    // x = 0, 0.05 (scores 1, 2): only the 2 survives; x = 0.5, 0.55 (3, 0.5): only the 3.
    const torch::Tensor x =
        torch::tensor({0.0f, 0.0f, 0.0f, 0.05f, 0.0f, 0.0f, 0.5f, 0.0f, 0.0f, 0.55f, 0.0f, 0.0f});
    const torch::Tensor dist = pairwise_distance(x.view({1, 4, 3}))[0];
    const torch::Tensor seeds = pick_seeds(dist, torch::tensor({1.0f, 2.0f, 3.0f, 0.5f}), 0.1, 2);
    EXPECT_THAT(std::vector<int64_t>(seeds.data_ptr<int64_t>(), seeds.data_ptr<int64_t>() + 2),
                ::testing::ElementsAre(2, 1));

    // A suppressed entry scores 0 and so ranks above an isolated negative logit.
    const torch::Tensor y = torch::tensor({0.0f, 0.0f, 0.0f, 1.0f, 0.0f, 0.0f, 1.05f, 0.0f, 0.0f});
    const torch::Tensor d2 = pairwise_distance(y.view({1, 3, 3}))[0];
    const torch::Tensor s2 = pick_seeds(d2, torch::tensor({-1.0f, 0.5f, 0.9f}), 0.1, 10);
    ASSERT_EQ(s2.size(0), 3);
    EXPECT_THAT(std::vector<int64_t>(s2.data_ptr<int64_t>(), s2.data_ptr<int64_t>() + 3),
                ::testing::ElementsAre(2, 1, 0));
}

TEST(PointDSCSolver, FeatureKnnReturnsNearestOthersInOrder) {
    std::vector<float> v;
    for (int i = 0; i < 5; ++i) {
        v.push_back(std::cos(0.3f * static_cast<float>(i * i)));
        v.push_back(std::sin(0.3f * static_cast<float>(i * i)));
    }
    // Unit vectors at 0, 0.3, 1.2, 2.7 and 4.8 (≡ −1.48) rad.
    const torch::Tensor f = torch::tensor(v).view({5, 2});
    const torch::Tensor idx = feature_knn(f, torch::tensor({0, 2}, torch::kInt64), 2);
    EXPECT_EQ(idx[0][0].item<int64_t>(), 1);  // 0.3 rad away
    EXPECT_EQ(idx[0][1].item<int64_t>(), 2);  // 1.2 rad (4 is 1.48 away)
    EXPECT_EQ(idx[1][0].item<int64_t>(), 1);  // 0.9 rad from 1.2
    EXPECT_EQ(idx[1][1].item<int64_t>(), 0);  // 1.2 rad (3 is 1.5 away)
}

TEST(PointDSCSolver, LeadingEigenvectorMatchesEigh) {
    torch::manual_seed(3);
    torch::Tensor M = torch::rand({3, 12, 12});
    M = (M + M.transpose(1, 2)) / 2;
    int64_t run = 0;
    const torch::Tensor v = leading_eigenvector(M, 200, &run);
    EXPECT_LT(run, 200);  // a positive matrix converges fast: the early exit fires
    const torch::Tensor expected = std::get<1>(torch::linalg_eigh(M)).select(2, 11).abs();
    EXPECT_LT(max_abs(v, expected), 1e-4);
    EXPECT_NEAR(torch::frobenius_norm(v, {1}).min().item<float>(), 1.0f, 1e-5);
}

TEST(PointDSCSolver, PostRefinementConvergesAndStopsWhenInliersSettle) {
    torch::manual_seed(4);
    const torch::Tensor R = rotation({1, 0, 1}, 0.8);
    const torch::Tensor t = torch::tensor({0.3f, 0.1f, -0.2f});
    const torch::Tensor src = torch::rand({50, 3}) * 2;
    torch::Tensor tgt = src.matmul(R.t()) + t;
    tgt.narrow(0, 30, 20).add_(torch::rand({20, 3}) + 1.0);  // 20 outliers, ≥ 1 m off
    // Start 0.5° and 1 cm off the truth.
    const torch::Tensor start = rigid(rotation({0, 1, 0}, 0.0087).matmul(R), t + 0.01);
    int64_t solves = 0;
    const torch::Tensor T = post_refinement(start, src, tgt, 0.1, 20, &solves);
    EXPECT_LT(max_abs(T, rigid(R, t)), 1e-4);
    EXPECT_EQ(solves, 1);  // 30 inliers before and after the first solve
}

TEST(PointDSCSolver, SolvesAStructuredSetAndFindsItsInliers) {
    // 60 inliers of a rigid motion whose features share a direction and whose logits are high,
    // 240 outliers with random features and low logits.
    torch::manual_seed(5);
    const int64_t n = 300;
    const torch::Tensor R = rotation({2, -1, 1}, 1.7);
    const torch::Tensor t = torch::tensor({1.0f, -0.5f, 0.25f});
    const torch::Tensor src = torch::rand({n, 3}) * 3;
    torch::Tensor tgt = src.matmul(R.t()) + t;
    tgt.narrow(0, 60, n - 60).copy_((torch::rand({n - 60, 3}) * 3).matmul(R.t()) + t);
    torch::Tensor features = torch::randn({n, 32});
    features.narrow(0, 0, 60).copy_(torch::ones({60, 32}) + 0.05 * torch::randn({60, 32}));
    features = features / torch::frobenius_norm(features, {1}, true);
    torch::Tensor logits = -torch::rand({n});
    logits.narrow(0, 0, 60).fill_(1.0);

    SeedSolverOptions options;
    const SeedSolution s =
        solve_seeds(logits, features, src, tgt, pairwise_distance(src.unsqueeze(0))[0],
                    torch::tensor({1.0f}), torch::tensor({0.1f}), options);
    ASSERT_TRUE(s.valid) << s.reason;
    EXPECT_EQ(s.seeds.size(0), 30);  // int(0.1 · 300)
    EXPECT_EQ(s.knn_idx.size(1), 40);
    EXPECT_LT(max_abs(s.final_trans, rigid(R, t)), 1e-4);
    const torch::Tensor truth = torch::arange(n) < 60;
    EXPECT_TRUE(torch::equal(s.refined_labels, truth));
    EXPECT_NEAR(s.seed_fitness[s.best_seed].item<float>(),
                s.initial_labels.sum().item<float>() / static_cast<float>(n), 1e-6);
}

TEST(PointDSCSolver, TooFewCorrespondencesIsInvalidNotAnError) {
    const torch::Tensor src = torch::rand({5, 3});
    const SeedSolution s =
        solve_seeds(torch::rand({5}), torch::rand({5, 4}), src, src, torch::zeros({5, 5}),
                    torch::tensor({1.0f}), torch::tensor({0.1f}));
    EXPECT_FALSE(s.valid);
    EXPECT_THAT(s.reason, ::testing::HasSubstr("5 correspondences"));
    EXPECT_TRUE(torch::equal(s.final_trans, torch::eye(4)));
}

TEST(PointDSCSolver, OptionsNameTheBadField) {
    SeedSolverOptions o;
    o.seed_ratio = 1.5;
    try {
        o.validate();
        FAIL() << "expected InvalidArgument";
    } catch (const InvalidArgument& e) {
        EXPECT_THAT(e.what(), ::testing::HasSubstr("SeedSolverOptions.seed_ratio = 1.5"));
    }
}

}  // namespace
}  // namespace gmf::models
