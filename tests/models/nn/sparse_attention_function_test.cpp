// SPDX-License-Identifier: MIT
// The exact sparse attention with autograd (sparse_attention_function.hpp) against the dense
// compatibility_attention: outputs and the gradients of q, k and v within float32 rounding, on β
// of the parity fixture's recipe (sparse) and of a high inlier ratio (dense rows), with rows of
// all-zero β, fully positive rows, a row where only the diagonal is positive, N not a multiple of
// the row block, both the AVX-512 width (D = 128) and the scalar one; then one PointDSC training
// step (loss and every parameter gradient) with the sparse path against the dense one.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "gmf/core/error.hpp"
#include "gmf/models/backbones/pointdsc.hpp"
#include "gmf/models/backbones/pointdsc_solver.hpp"
#include "gmf/models/nn/geometry.hpp"
#include "gmf/models/nn/nonlocal_block.hpp"
#include "gmf/models/nn/sparse_attention_function.hpp"
#include "models/cube_correspondences.hpp"
#include "models/parity_util.hpp"

namespace gmf::models {
namespace {

using Points = test_sets::CubeCorrespondences;
constexpr auto cube_points = test_sets::cube_correspondences;

torch::Tensor cube_beta(int64_t batch, int64_t n, double inliers, uint64_t seed) {
    const Points p = cube_points(batch, n, inliers, seed);
    return spatial_compatibility(pairwise_distance(p.src), pairwise_distance(p.tgt),
                                 torch::full({1}, 0.1f));
}

using parity::normwise;

struct AttentionResult {
    torch::Tensor out, dq, dk, dv;
};

AttentionResult run_attention(const torch::Tensor& q0, const torch::Tensor& k0,
                              const torch::Tensor& v0, const torch::Tensor& beta,
                              const torch::Tensor& weight, bool sparse) {
    torch::Tensor q = q0.clone().requires_grad_(true);
    torch::Tensor k = k0.clone().requires_grad_(true);
    torch::Tensor v = v0.clone().requires_grad_(true);
    SparseAttentionOptions o;
    o.row_block = 64;
    const torch::Tensor out =
        sparse ? sparse_compatibility_attention(q, k, v, SparseCompatibility::from_dense(beta), o)
               : compatibility_attention(q, k, v, beta);
    (out * weight).sum().backward();
    return {out.detach(), q.grad(), k.grad(), v.grad()};
}

// β with the rows the collapsed form treats specially: row 0 all zero (its softmax is uniform,
// its message the mean of v), row 1 all positive (no β = 0 key: c = 0), row 2 only the diagonal,
// row 3 positive everywhere but one key; the rest as the recipe gives.
torch::Tensor with_special_rows(torch::Tensor beta) {
    beta = beta.clone();
    const int64_t n = beta.size(1);
    for (int64_t b = 0; b < beta.size(0); ++b) {
        beta[b][0].zero_();
        beta[b][1].copy_(torch::rand({n}) * 0.9 + 0.1);
        beta[b][2].zero_();
        beta[b][2][2] = 1.0f;
        beta[b][3].copy_(torch::rand({n}) * 0.9 + 0.1);
        beta[b][3][n / 2] = 0.0f;
    }
    return beta;
}

void expect_attention_matches(const torch::Tensor& beta, int64_t heads, int64_t d, double spread,
                              const std::string& what) {
    const int64_t batch = beta.size(0), n = beta.size(1);
    torch::manual_seed(11);
    // spread scales q so that some logits reach several units: peaked softmax rows, and rows
    // where the β = 0 keys (logit 0) dominate.
    const torch::Tensor q = torch::randn({batch, heads, d, n}) * spread;
    const torch::Tensor k = torch::randn({batch, heads, d, n});
    const torch::Tensor v = torch::randn({batch, heads, d, n});
    const torch::Tensor w = torch::randn({batch, heads, d, n});
    const AttentionResult dense = run_attention(q, k, v, beta, w, false);
    const AttentionResult sparse = run_attention(q, k, v, beta, w, true);
    EXPECT_LT(normwise(sparse.out, dense.out), 2e-6) << what << ": message";
    EXPECT_LT(normwise(sparse.dq, dense.dq), 2e-5) << what << ": dq";
    EXPECT_LT(normwise(sparse.dk, dense.dk), 2e-5) << what << ": dk";
    EXPECT_LT(normwise(sparse.dv, dense.dv), 2e-5) << what << ": dv";
    // The all-zero row: a uniform softmax, so no gradient reaches q_0.
    EXPECT_EQ(sparse.dq.select(3, 0).abs().max().item<float>(), 0.0f) << what;
}

TEST(SparseCompatibility, FromDenseStoresThePositiveEntriesAndTheirTranspose) {
    const torch::Tensor beta = with_special_rows(cube_beta(2, 157, 0.1, 1));
    const SparseCompatibility s = SparseCompatibility::from_dense(beta);
    EXPECT_EQ(s.nonzeros(), (beta > 0).sum().item<int64_t>());
    EXPECT_NEAR(s.density(), static_cast<double>(s.nonzeros()) / (2.0 * 157 * 157), 1e-12);
    // Rebuild β from the rows and from the columns.
    torch::Tensor by_rows = torch::zeros_like(beta), by_cols = torch::zeros_like(beta);
    const auto rp = s.row_ptr.accessor<int64_t, 2>();
    const auto cp = s.col_ptr.accessor<int64_t, 2>();
    const int32_t* col = s.col.data_ptr<int32_t>();
    const float* val = s.val.data_ptr<float>();
    const int32_t* crow = s.col_row.data_ptr<int32_t>();
    const int64_t* cpos = s.col_pos.data_ptr<int64_t>();
    for (int64_t b = 0; b < 2; ++b) {
        for (int64_t i = 0; i < 157; ++i) {
            for (int64_t p = rp[b][i]; p < rp[b][i + 1]; ++p) by_rows[b][i][col[p]] = val[p];
            for (int64_t x = cp[b][i]; x < cp[b][i + 1]; ++x) {
                ASSERT_EQ(col[cpos[x]], i);
                if (x > cp[b][i]) {
                    ASSERT_LT(crow[x - 1], crow[x]);
                }
                by_cols[b][crow[x]][i] = val[cpos[x]];
            }
        }
    }
    EXPECT_TRUE(torch::equal(by_rows, beta));
    EXPECT_TRUE(torch::equal(by_cols, beta));
}

TEST(SparseCompatibility, FromPointsEqualsFromTheDenseBetaBitForBit) {
    for (const double inliers : {0.1, 0.7}) {
        const Points p = cube_points(3, 203, inliers, 7);  // 203: not a multiple of the row block
        const torch::Tensor sigma = torch::full({1}, 0.1f);
        const SparseCompatibility a = SparseCompatibility::from_points(p.src, p.tgt, sigma);
        const SparseCompatibility b = SparseCompatibility::from_dense(spatial_compatibility(
            pairwise_distance(p.src), pairwise_distance(p.tgt), sigma));
        EXPECT_TRUE(torch::equal(a.row_ptr, b.row_ptr)) << inliers;
        EXPECT_TRUE(torch::equal(a.col, b.col)) << inliers;
        EXPECT_TRUE(torch::equal(a.val, b.val)) << inliers;
        EXPECT_TRUE(torch::equal(a.col_ptr, b.col_ptr)) << inliers;
        EXPECT_TRUE(torch::equal(a.col_row, b.col_row)) << inliers;
        EXPECT_TRUE(torch::equal(a.col_pos, b.col_pos)) << inliers;
    }
}

TEST(SparseAttentionFunction, MatchesTheDenseFormAndItsGradientsOnRecipeBeta) {
    // N = 301: not a multiple of the 64-row block; 10 % inliers: ~8 % β > 0.
    const torch::Tensor beta = with_special_rows(cube_beta(2, 301, 0.1, 2));
    expect_attention_matches(beta, 1, 128, 1.0, "recipe β, D = 128");
    expect_attention_matches(beta, 1, 128, 4.0, "recipe β, D = 128, peaked");
    expect_attention_matches(beta, 2, 12, 2.0, "recipe β, 2 heads of D = 12 (scalar)");
}

TEST(SparseAttentionFunction, MatchesTheDenseFormAndItsGradientsWithDenseRows) {
    // 70 % inliers: the inliers' rows and columns have most keys positive (the complement form).
    const torch::Tensor beta = with_special_rows(cube_beta(2, 230, 0.7, 3));
    const double density = (beta > 0).to(torch::kFloat64).mean().item<double>();
    EXPECT_GT(density, 0.5);
    expect_attention_matches(beta, 1, 128, 1.0, "dense β, D = 128");
    expect_attention_matches(beta, 1, 16, 3.0, "dense β, D = 16");
}

TEST(SparseAttentionFunction, RejectsWhatItDoesNotTake) {
    const torch::Tensor beta = cube_beta(1, 40, 0.1, 4);
    const SparseCompatibility s = SparseCompatibility::from_dense(beta);
    const torch::Tensor q = torch::randn({1, 1, 16, 40});
    EXPECT_THROW(sparse_compatibility_attention(q, q, q.narrow(3, 0, 39), s), InvalidArgument);
    EXPECT_THROW(sparse_compatibility_attention(q.to(torch::kFloat64), q, q, s), InvalidArgument);
    EXPECT_THROW(sparse_compatibility_attention(q, q, q, SparseCompatibility{}), InvalidArgument);
    EXPECT_THROW(SparseCompatibility::from_dense(torch::rand({2, 3, 4})), InvalidArgument);
    SparseAttentionOptions o;
    o.row_block = 0;
    EXPECT_THROW(sparse_compatibility_attention(q, q, q, s, o), InvalidArgument);
}

// One training step's loss (BCE on the logits + a spectral-matching-like term on M, the features'
// similarity) and every parameter gradient.
struct StepResult {
    double loss = 0;
    std::vector<std::pair<std::string, torch::Tensor>> grads;
};

torch::Tensor step_loss(const torch::Tensor& logits, const torch::Tensor& similarity,
                        const torch::Tensor& labels) {
    const torch::Tensor gt = labels.unsqueeze(2) * labels.unsqueeze(1);  // inlier pairs
    return torch::binary_cross_entropy_with_logits(logits, labels) +
           (similarity - gt).pow(2).mean();
}

StepResult finish_step(PointDSC& model, const torch::Tensor& loss) {
    loss.backward();
    StepResult r;
    r.loss = loss.item<double>();
    for (const auto& q : model->named_parameters()) {
        if (q.value().requires_grad()) {
            r.grads.emplace_back(q.key(), q.value().grad().to(torch::kFloat64));
        }
    }
    return r;
}

PointDSC step_model(bool sparse, torch::ScalarType dtype) {
    torch::manual_seed(5);
    PointDSC model(PointDSCOptions().num_layers(3).sparse_training(sparse));
    model->to(dtype);
    model->train();
    return model;
}

// PointDSC's training forward as the backbone runs it (float32 only: BackboneInput's contract).
StepResult backbone_step(bool sparse, const Points& p) {
    const BackboneInput in = BackboneInput::from_points(p.src, p.tgt);
    PointDSC model = step_model(sparse, torch::kFloat32);
    EXPECT_EQ(model->uses_sparse_training(in), sparse);
    const BackboneOutput out = model->forward(in);
    return finish_step(model, step_loss(out.logits, out.similarity, p.labels));
}

// The same network step from its parts, in any dtype, with the dense β (the float64 truth).
StepResult network_step(torch::ScalarType dtype, const Points& p) {
    const BackboneInput in = BackboneInput::from_points(p.src, p.tgt);
    PointDSC model = step_model(false, dtype);
    torch::Tensor beta;
    {
        torch::NoGradGuard no_grad;
        beta = spatial_compatibility(pairwise_distance(in.src.to(dtype)),
                                     pairwise_distance(in.tgt.to(dtype)), model->sigma_spat);
    }
    const torch::Tensor feat = model->encoder->forward(in.corr.to(dtype).permute({0, 2, 1}), beta);
    const torch::Tensor logits = model->classification->forward(feat).squeeze(1);
    const torch::Tensor normed = torch::nn::functional::normalize(
        feat.permute({0, 2, 1}), torch::nn::functional::NormalizeFuncOptions().p(2).dim(-1));
    return finish_step(model,
                       step_loss(logits, feature_similarity(normed, model->sigma), p.labels.to(dtype)));
}

TEST(SparseAttentionFunction, PointDSCTrainingStepMatchesTheDensePath) {
    const Points p = cube_points(2, 250, 0.3, 6);
    // The float64 dense step is the truth; the sparse float32 step must be as close to it as the
    // dense float32 step is (both are float32 roundings of one function). Several gradients are
    // zero in exact arithmetic (a bias right before a BatchNorm, projection_v's bias under a
    // softmax whose weights sum to 1) and pure rounding in float32, hence errors against the
    // truth rather than a relative difference of the two float32 gradients.
    const StepResult truth = network_step(torch::kFloat64, p);
    const StepResult dense = backbone_step(false, p);
    const StepResult sparse = backbone_step(true, p);
    EXPECT_NEAR(dense.loss, truth.loss, 1e-5 * std::abs(truth.loss));
    EXPECT_NEAR(sparse.loss, truth.loss, 1e-5 * std::abs(truth.loss));
    ASSERT_EQ(sparse.grads.size(), truth.grads.size());
    ASSERT_EQ(dense.grads.size(), truth.grads.size());
    double global = 0;
    for (const auto& [name, g] : truth.grads) global = std::max(global, g.abs().max().item<double>());
    double worst_sparse = 0, worst_dense = 0;
    for (size_t i = 0; i < truth.grads.size(); ++i) {
        ASSERT_EQ(sparse.grads[i].first, truth.grads[i].first);
        const torch::Tensor& g = truth.grads[i].second;
        const double own = g.abs().max().item<double>();
        const double es = (sparse.grads[i].second - g).abs().max().item<double>();
        const double ed = (dense.grads[i].second - g).abs().max().item<double>();
        // Within 4× the dense float32 error, or within 1e-5 of this gradient's own size (and
        // 1e-6 of the largest gradient, for the rounding-only ones).
        EXPECT_LE(es, std::max({4 * ed, 1e-5 * own, 1e-6 * global})) << truth.grads[i].first;
        if (own > 1e-3 * global) {
            worst_sparse = std::max(worst_sparse, es / own);
            worst_dense = std::max(worst_dense, ed / own);
        }
    }
    std::printf("      parameter gradients against float64, worst max|err| / max|g|: sparse %.2e, "
                "dense %.2e; loss %.8f / %.8f / %.8f (f64 / dense / sparse)\n",
                worst_sparse, worst_dense, truth.loss, dense.loss, sparse.loss);
}

}  // namespace
}  // namespace gmf::models
