// SPDX-License-Identifier: MIT
// The memory-bounded PointDSC path (issue 3 item 7) against the dense reference form: the row
// kernels and CompatibilityGraph bit for bit, the tiled/sparse attention within float32 rounding
// (including the rows where the β = 0 keys dominate the softmax), the row-wise NMS exactly, and
// the whole backbone with identical discrete outputs.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "gmf/core/error.hpp"
#include "gmf/models/backbones/pointdsc.hpp"
#include "gmf/models/nn/geometry.hpp"
#include "gmf/models/nn/nonlocal_block.hpp"
#include "gmf/models/nn/pair_kernels.hpp"
#include "gmf/models/nn/sparse_attention_kernel.hpp"
#include "gmf/models/nn/tiled_attention.hpp"
#include "models/parity_util.hpp"

namespace gmf::models {
namespace {

// The parity fixture's recipe at any N (README of ../shared/data/reference/pointdsc_3dmatch):
// a 3 m cube, a rigid motion, 10 % inliers with 1 cm noise, the outliers uniform in the moved
// cube. β then has ~8 % non-zeros: the inliers' clique plus chance agreements.
struct TiledCase {
    torch::Tensor src, tgt;  // [B, n, 3]
};

TiledCase cube_case(int64_t batch, int64_t n, uint64_t seed) {
    torch::manual_seed(seed);
    const torch::Tensor src = torch::rand({batch, n, 3}) * 3;
    const torch::Tensor R = std::get<0>(torch::linalg::qr(torch::randn({3, 3})));
    const torch::Tensor t = torch::rand({3}) * 2 - 1;
    torch::Tensor tgt = (torch::rand({batch, n, 3}) * 3).matmul(R.t()) + t;
    const torch::Tensor inlier = torch::rand({batch, n}) < 0.1;
    const torch::Tensor moved = src.matmul(R.t()) + t + 0.01 * torch::randn({batch, n, 3});
    tgt = torch::where(inlier.unsqueeze(-1), moved, tgt);
    return {src, tgt};
}

torch::Tensor dense_beta(const TiledCase& c, double sigma_d) {
    return spatial_compatibility(pairwise_distance(c.src), pairwise_distance(c.tgt),
                                 torch::full({1}, sigma_d, torch::kFloat32));
}

using parity::normwise;

TEST(PairKernels, DistanceAndCompatibilityRowsAreTheDenseEntriesBitForBit) {
    const TiledCase c = cube_case(1, 301, 1);  // 301: the vector loops' scalar tails run too
    const torch::Tensor src = c.src[0].contiguous(), tgt = c.tgt[0].contiguous();
    const auto ps = kernels::to_soa(src.data_ptr<float>(), 301);
    const auto pt = kernels::to_soa(tgt.data_ptr<float>(), 301);
    const torch::Tensor dist = pairwise_distance(c.src)[0];
    const torch::Tensor beta = dense_beta(c, 0.1)[0];
    std::vector<float> row(301);
    const float s = 0.1f;
    for (int64_t i = 0; i < 301; ++i) {
        kernels::distance_row(ps, i, row.data());
        ASSERT_TRUE(torch::equal(torch::tensor(row), dist[i])) << "distance row " << i;
        kernels::compatibility_row(ps, pt, i, s * s, row.data());
        ASSERT_TRUE(torch::equal(torch::tensor(row), beta[i])) << "β row " << i;
    }
}

TEST(CompatibilityGraph, StoresExactlyThePositiveEntriesTileByTile) {
    const TiledCase c = cube_case(2, 500, 2);
    const torch::Tensor sigma = torch::full({1}, 0.1f);
    const torch::Tensor beta = dense_beta(c, 0.1);
    CompatibilityTiling tiling;
    tiling.tile_rows = 37;  // does not divide N
    const CompatibilityGraph g = CompatibilityGraph::build(c.src, c.tgt, sigma, tiling);
    EXPECT_EQ(g.batch_size(), 2);
    EXPECT_EQ(g.num_nodes(), 500);
    EXPECT_EQ(g.tiles(0).size(), 14u);
    EXPECT_EQ(g.dense_tiles(), 0);
    EXPECT_TRUE(torch::equal(g.to_dense(), beta));
    EXPECT_EQ(g.nonzeros(), (beta > 0).sum().item<int64_t>());
    EXPECT_NEAR(g.density(), 0.08, 0.03);
    EXPECT_EQ(g.stored_bytes(), g.nonzeros() * 8 + 2 * (500 + 14) * 8);

    tiling.max_sparse_density = 0;  // every tile dense: nothing stored, rows recomputed
    const CompatibilityGraph d = CompatibilityGraph::build(c.src, c.tgt, sigma, tiling);
    EXPECT_EQ(d.dense_tiles(), 28);
    EXPECT_EQ(d.stored_bytes(), 0);
    EXPECT_TRUE(torch::equal(d.to_dense(), beta));
    EXPECT_TRUE(torch::equal(d.dense_rows(1, 100, 137), beta[1].narrow(0, 100, 37)));
}

TEST(CompatibilityGraph, OptionsAndInputsAreChecked) {
    const TiledCase c = cube_case(1, 20, 3);
    CompatibilityTiling tiling;
    tiling.max_sparse_density = 1.5;
    EXPECT_THAT([&] { CompatibilityGraph::build(c.src, c.tgt, torch::ones({1}), tiling); },
                ::testing::ThrowsMessage<InvalidArgument>(
                    ::testing::HasSubstr("CompatibilityTiling.max_sparse_density")));
    EXPECT_THROW(CompatibilityGraph::build(c.src, c.tgt.narrow(1, 0, 19), torch::ones({1})),
                 InvalidArgument);
}

struct AttentionCase {
    torch::Tensor q, k, v;  // [B, H, D, N]
};

AttentionCase attention_case(int64_t batch, int64_t heads, int64_t d, int64_t n, double scale,
                             uint64_t seed) {
    torch::manual_seed(seed);
    return {torch::randn({batch, heads, d, n}) * scale, torch::randn({batch, heads, d, n}) * scale,
            torch::randn({batch, heads, d, n})};
}

// The tiled form against the dense one for sparse tiles, dense tiles and a mix, with tile and
// key-block sizes that do not divide N, several heads, D without and with a vector tail. Both are
// float32 evaluations of the same sums in different orders: each is compared with a float64
// evaluation, and the tiled one must be as accurate as the dense one (within a small factor).
TEST(TiledAttention, EqualsTheDenseFormWithinFloat32Rounding) {
    const TiledCase c = cube_case(2, 700, 4);
    const torch::Tensor sigma = torch::full({1}, 0.1f);
    const torch::Tensor beta = dense_beta(c, 0.1);
    for (const int64_t d : {128, 12}) {
        const AttentionCase a = attention_case(2, 2, d, 700, 2.0, 5);
        const torch::Tensor dense = compatibility_attention(a.q, a.k, a.v, beta);
        const torch::Tensor exact =
            compatibility_attention(a.q.to(torch::kFloat64), a.k.to(torch::kFloat64),
                                    a.v.to(torch::kFloat64), beta.to(torch::kFloat64));
        const double dense_err = normwise(dense, exact);
        for (const double max_density : {1.0, 0.0, 0.083}) {
            CompatibilityTiling tiling;
            tiling.tile_rows = 45;
            tiling.key_block = 100;
            tiling.max_sparse_density = max_density;
            const CompatibilityGraph g = CompatibilityGraph::build(c.src, c.tgt, sigma, tiling);
            const torch::Tensor tiled = tiled_compatibility_attention(a.q, a.k, a.v, g);
            ASSERT_EQ(tiled.sizes(), dense.sizes());
            const double err = normwise(tiled, exact);
            std::printf(
                "[tiled] D %ld, %ld of %ld tiles dense: tiled %.3g, dense %.3g (vs float64)\n",
                static_cast<long>(d), static_cast<long>(g.dense_tiles()),
                static_cast<long>(2 * g.tiles(0).size()), err, dense_err);
            EXPECT_LT(err, 3 * dense_err + 1e-6);
            EXPECT_LT(normwise(tiled, dense), 1e-4);  // the parity tolerance
        }
    }
}

// Rows where the β = 0 keys carry (almost) all of the softmax weight: the stored logits are very
// negative, so the message is nearly the mean of v over the few incompatible keys. A wide σ_d
// makes most rows "dense" (more than half compatible), which the kernel evaluates without the
// Σ_all v − Σ_S v cancellation; a float64 dense evaluation is the reference.
TEST(TiledAttention, RowsDominatedByIncompatibleKeysStayAccurate) {
    const TiledCase c = cube_case(1, 400, 6);
    for (const double sigma_d : {0.1, 1.0}) {
        const torch::Tensor sigma = torch::full({1}, static_cast<float>(sigma_d));
        torch::manual_seed(7);
        const torch::Tensor dir = torch::randn({1, 1, 16, 1});
        const torch::Tensor q = dir.expand({1, 1, 16, 400}) * 30;
        const torch::Tensor k =
            -dir.expand({1, 1, 16, 400}) * 30 + 0.1 * torch::randn({1, 1, 16, 400});
        const torch::Tensor v = torch::randn({1, 1, 16, 400}) + 3;
        const torch::Tensor beta = dense_beta(c, sigma_d);
        const torch::Tensor reference =
            compatibility_attention(q.to(torch::kFloat64), k.to(torch::kFloat64),
                                    v.to(torch::kFloat64), beta.to(torch::kFloat64));
        CompatibilityTiling tiling;
        tiling.max_sparse_density = 1.0;
        tiling.tile_rows = 64;
        const CompatibilityGraph g = CompatibilityGraph::build(c.src, c.tgt, sigma, tiling);
        const double err = normwise(tiled_compatibility_attention(q, k, v, g), reference);
        const double dense_err = normwise(compatibility_attention(q, k, v, beta), reference);
        std::printf("[tiled] σ_d %.1f density %.3f: tiled %.3g, dense float32 %.3g\n", sigma_d,
                    g.density(), err, dense_err);
        EXPECT_LT(err, 1e-5);
    }
}

// The raw kernel in each instruction set this CPU has (scalar, AVX2 + FMA, AVX-512F) on one tile
// of 3DMatch-like rows, against float64 evaluated from the same entries.
TEST(SparseAttentionKernel, EveryInstructionSetGivesTheSameMessages) {
    const TiledCase c = cube_case(1, 333, 16);
    CompatibilityTiling tiling;
    tiling.tile_rows = 333;
    const CompatibilityGraph g =
        CompatibilityGraph::build(c.src, c.tgt, torch::full({1}, 0.1f), tiling);
    const CompatibilityTile& tile = g.tiles(0).at(0);
    const torch::Tensor beta = g.to_dense()[0].to(torch::kFloat64);
    for (const int64_t d : {128, 48, 20}) {
        torch::manual_seed(17);
        const torch::Tensor q = torch::randn({333, d}) * 2, k = torch::randn({333, d}) * 2;
        const torch::Tensor v = torch::randn({333, d});
        const torch::Tensor v_sum = v.to(torch::kFloat64).sum(0).to(torch::kFloat32);
        const torch::Tensor logits =
            beta * q.to(torch::kFloat64).matmul(k.to(torch::kFloat64).t()) / std::sqrt(double(d));
        const torch::Tensor exact = torch::softmax(logits, -1).matmul(v.to(torch::kFloat64));
        kernels::KeyValues kv;
        kv.k = k.data_ptr<float>();
        kv.v = v.data_ptr<float>();
        kv.v_sum = v_sum.data_ptr<float>();
        kv.n = 333;
        kv.d = d;
        kernels::SparseRows rows;
        rows.num_rows = 333;
        rows.row_ptr = tile.row_ptr.data();
        rows.col = tile.col.data();
        rows.val = tile.val.data();
        for (const auto isa :
             {kernels::SparseAttentionIsa::kScalar, kernels::SparseAttentionIsa::kAvx2,
              kernels::SparseAttentionIsa::kAvx512}) {
            if (!kernels::sparse_attention_supported(isa, d)) continue;
            torch::Tensor out = torch::empty({333, d});
            kernels::SparseAttentionScratch scratch;
            kernels::sparse_attention_rows(q.data_ptr<float>(), kv, rows,
                                           static_cast<float>(std::sqrt(double(d))), 64,
                                           out.data_ptr<float>(), scratch, isa);
            EXPECT_LT(normwise(out, exact), 2e-6) << "d " << d << " isa " << static_cast<int>(isa);
        }
    }
}

TEST(TiledAttention, RefusesInputsThatNeedGradients) {
    const TiledCase c = cube_case(1, 50, 8);
    const CompatibilityGraph g = CompatibilityGraph::build(c.src, c.tgt, torch::full({1}, 0.1f));
    AttentionCase a = attention_case(1, 1, 8, 50, 1.0, 9);
    a.q.requires_grad_(true);
    EXPECT_THAT([&] { tiled_compatibility_attention(a.q, a.k, a.v, g); },
                ::testing::ThrowsMessage<InvalidArgument>(::testing::HasSubstr("no backward")));
    torch::NoGradGuard no_grad;
    EXPECT_NO_THROW(tiled_compatibility_attention(a.q, a.k, a.v, g));
    EXPECT_THROW(tiled_compatibility_attention(a.q.narrow(3, 0, 49), a.k, a.v, g), InvalidArgument);
}

TEST(TiledSolver, RowwiseNmsPicksTheSameSeeds) {
    const TiledCase c = cube_case(1, 900, 10);
    torch::manual_seed(11);
    // Rounded scores make ties, which must not suppress each other in either form.
    const torch::Tensor scores = torch::round(torch::randn({900}) * 4) / 4;
    const torch::Tensor dist = pairwise_distance(c.src)[0];
    for (const double radius : {0.1, 0.3}) {
        const torch::Tensor dense = pick_seeds(dist, scores, radius, 90);
        const torch::Tensor rowwise = pick_seeds_from_points(c.src[0], scores, radius, 90);
        EXPECT_TRUE(torch::equal(dense, rowwise)) << "radius " << radius;
    }
}

TEST(TiledSolver, TilingTheSeedStagesChangesNothing) {
    const TiledCase c = cube_case(1, 600, 12);
    torch::manual_seed(13);
    const torch::Tensor f = torch::nn::functional::normalize(
        torch::randn({600, 32}), torch::nn::functional::NormalizeFuncOptions().dim(-1));
    const torch::Tensor logits = torch::randn({600});
    const torch::Tensor sigma = torch::ones({1}), sigma_d = torch::full({1}, 0.1f);
    SeedSolverOptions whole;
    SeedSolverOptions tiled;
    tiled.tile_elements = 7 * 600;  // 7 seed rows per tile: 9 tiles for the 60 seeds
    const torch::Tensor dist = pairwise_distance(c.src)[0];
    const SeedSolution a = solve_seeds(logits, f, c.src[0], c.tgt[0], dist, sigma, sigma_d, whole);
    const SeedSolution b =
        solve_seeds(logits, f, c.src[0], c.tgt[0], torch::Tensor(), sigma, sigma_d, tiled);
    ASSERT_TRUE(a.valid && b.valid);
    EXPECT_TRUE(torch::equal(a.seeds, b.seeds));
    EXPECT_TRUE(torch::equal(a.knn_idx, b.knn_idx));
    EXPECT_TRUE(torch::equal(a.seed_fitness, b.seed_fitness));
    EXPECT_EQ(a.best_seed, b.best_seed);
    EXPECT_TRUE(torch::equal(a.initial_labels, b.initial_labels));
    EXPECT_TRUE(torch::equal(a.final_trans, b.final_trans));
    tiled.tile_elements = 0;
    EXPECT_THROW(tiled.validate(), InvalidArgument);
}

// The whole backbone: the tiled form gives the dense form's features and logits within rtol and
// the same seeds, labels and transform, with several tiles, and kAuto picks it under no-grad.
TEST(TiledPointDSC, InferenceMatchesTheDenseForm) {
    const TiledCase c = cube_case(2, 1200, 14);
    const BackboneInput in = BackboneInput::from_points(c.src, c.tgt);
    PointDSC dense(PointDSCOptions().num_layers(4).evaluation(PointDSCEvaluation::kDense));
    dense->eval();
    CompatibilityTiling tiling;
    tiling.tile_rows = 100;
    tiling.key_block = 256;
    PointDSC tiled(PointDSCOptions().num_layers(4).tiling(tiling));
    tiled->eval();
    torch::NoGradGuard no_grad;
    for (const auto& item : dense->named_parameters()) {
        tiled->named_parameters()[item.key()].copy_(item.value());
    }
    for (const auto& item : dense->named_buffers()) {
        tiled->named_buffers()[item.key()].copy_(item.value());
    }
    EXPECT_TRUE(tiled->uses_tiled(in));
    EXPECT_FALSE(dense->uses_tiled(in));
    const PointDSCInference a = dense->infer_detailed(in);
    const PointDSCInference b = tiled->infer_detailed(in);
    ASSERT_TRUE(b.graph);
    EXPECT_FALSE(b.compatibility.defined());
    EXPECT_TRUE(torch::equal(b.graph->to_dense(), a.compatibility));
    const double features = normwise(b.features, a.features);
    const double logits = normwise(b.logits, a.logits);
    std::printf("[tiled] PointDSC N=1200: features %.3g, logits %.3g\n", features, logits);
    EXPECT_LT(features, 1e-4);
    EXPECT_LT(logits, 1e-4);
    for (size_t s = 0; s < 2; ++s) {
        EXPECT_TRUE(torch::equal(a.sets[s].seeds, b.sets[s].seeds)) << "set " << s;
        EXPECT_TRUE(torch::equal(a.sets[s].initial_labels, b.sets[s].initial_labels));
        EXPECT_TRUE(torch::equal(a.sets[s].refined_labels, b.sets[s].refined_labels));
        EXPECT_LT((a.sets[s].final_trans - b.sets[s].final_trans).abs().max().item<float>(), 1e-5);
    }
}

TEST(TiledPointDSC, TrainingKeepsTheDenseDifferentiableForm) {
    PointDSC model(PointDSCOptions().num_layers(2).num_channels(16));
    const TiledCase c = cube_case(1, 64, 15);
    const BackboneInput in = BackboneInput::from_points(c.src, c.tgt);
    model->train();
    EXPECT_FALSE(model->uses_tiled(in));  // grad mode on: kAuto is dense
    model->forward(in).logits.sum().backward();
    EXPECT_TRUE(model->encoder->nonlocal[0]->projection_q->weight.grad().defined());
    model->options.evaluation(PointDSCEvaluation::kTiled);
    EXPECT_THAT([&] { model->forward(in); },
                ::testing::ThrowsMessage<InvalidArgument>(::testing::HasSubstr("no backward")));
}

}  // namespace
}  // namespace gmf::models
