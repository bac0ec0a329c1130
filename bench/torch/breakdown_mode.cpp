// SPDX-License-Identifier: MIT
// --breakdown=N: PointDSC's tiled form stage by stage (wall and process CPU, ms), to see which
// stage an inference time in the table goes to. The stages are called one by one as infer runs
// them, then the whole solver once more as one call.
#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdio>
#include <ctime>
#include <string>
#include <utility>
#include <vector>

#include "bench_common.hpp"
#include "gmf/models/nn/geometry.hpp"
#include "modes.hpp"

namespace gmf::bench {

using namespace gmf::models;

int run_breakdown(int64_t n, int repetitions) {
    const BenchSet set = bench_set(n);
    const BackboneInput in = bench_input(set);
    PointDSC model = pointdsc_model(PointDSCEvaluation::kTiled);
    model->eval();
    torch::NoGradGuard no_grad;
    const auto cpu_ms = [] {
        timespec t{};
        clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
        return static_cast<double>(t.tv_sec) * 1e3 + static_cast<double>(t.tv_nsec) * 1e-6;
    };
    const auto wall_ms = [] {
        return std::chrono::duration<double, std::milli>(
                   std::chrono::steady_clock::now().time_since_epoch())
            .count();
    };
    std::printf("| stage (N = %ld, tiled) | wall ms | cpu ms |\n|---|---|---|\n",
                static_cast<long>(n));
    for (int rep = 0; rep <= repetitions; ++rep) {
        std::vector<std::pair<std::string, std::pair<double, double>>> rows;
        double w = wall_ms(), c = cpu_ms();
        const auto lap = [&](const std::string& name) {
            const double w1 = wall_ms(), c1 = cpu_ms();
            rows.push_back({name, {w1 - w, c1 - c}});
            w = w1;
            c = c1;
        };
        const CompatibilityGraph graph = model->compatibility_graph(in);
        lap("β graph (row tiles)");
        const torch::Tensor feat = model->encoder->forward(in.corr.permute({0, 2, 1}), graph);
        lap("encoder: 12 × (PointCN + tiled NonLocal)");
        const torch::Tensor logits = model->classification->forward(feat).squeeze(1);
        const torch::Tensor normed = torch::nn::functional::normalize(
            feat.permute({0, 2, 1}), torch::nn::functional::NormalizeFuncOptions().dim(-1));
        lap("head + normalise");
        const auto max_seeds = static_cast<int64_t>(static_cast<double>(n) * 0.1);
        const torch::Tensor seeds = pick_seeds_from_points(
            in.src[0], logits[0], model->options.solver().nms_radius, max_seeds);
        lap("NMS (row-wise)");
        const SeedSolverOptions& so = model->options.solver();
        const torch::Tensor knn = feature_knn(normed[0], seeds, so.k, so.tile_elements);
        lap("  solver: seeds' feature kNN");
        const torch::Tensor M = local_consistency(normed[0], in.src[0], in.tgt[0], knn,
                                                  model->sigma, model->sigma_spat);
        lap("  solver: local M (S × k × k)");
        const torch::Tensor eig = leading_eigenvector(M, so.num_iterations);
        lap("  solver: power iteration");
        const int64_t s = seeds.size(0);
        const torch::Tensor flat = knn.reshape({-1});
        const torch::Tensor hyp = weighted_procrustes(
            in.src[0].index_select(0, flat).view({s, so.k, 3}),
            in.tgt[0].index_select(0, flat).view({s, so.k, 3}), eig / (eig.sum(-1, true) + 1e-6));
        lap("  solver: weighted SVD per seed");
        const torch::Tensor refined = post_refinement(hyp[0], in.src[0], in.tgt[0],
                                                      so.refine_threshold, so.refine_iterations);
        lap("  solver: post-refinement");
        benchmark::DoNotOptimize(refined.data_ptr());
        const SeedSolution sol =
            solve_seeds(logits[0], normed[0], in.src[0], in.tgt[0], torch::Tensor(), model->sigma,
                        model->sigma_spat, model->options.solver());
        lap("whole solver (NMS again + kNN + SM + SVD + hypotheses + refine)");
        benchmark::DoNotOptimize(sol.final_trans.data_ptr());
        if (rep == 0) continue;  // warm-up
        for (const auto& [name, t] : rows) {
            std::printf("| %s | %.1f | %.1f |\n", name.c_str(), t.first, t.second);
        }
    }
    return 0;
}

}  // namespace gmf::bench
