// SPDX-License-Identifier: MIT
// What gmf_torch_bench's modes share: the configuration names, the inputs, the models and the flag
// parsing, so that every mode measures the same models on the same sets.
//
// Configurations ("models"):
//   pointdsc-tiled   PointDSC, row tiles + exact sparse attention (the CPU inference form)
//   pointdsc-dense   PointDSC in the reference's dense form (every N×N matrix materialised)
//   pointcn          GMF's 3DRegNet (PointDSC's network without NonLocal, context norm) + wSVD
//   3dregnet         the original 3DRegNet with its regression head's pose
//   dgr              DGR: 6-D sparse ResUNetBN2C (236 M parameters) + weighted Procrustes and the
//                    safeguard (RANSAC when Σw < max(200, 0.05·N))
// Training steps: the same names (pointdsc = its default BCE + SM loss, as the trainer runs it:
// the NonLocal attention through the exact sparse Function, PointDSCOptions::sparse_training)
// plus pointdsc-bce (BCE + Adam lr 1e-4 without weight decay: exactly the step
// scripts/pointdsc_reference_bench.py --train-step times), and both again with the dense N×N
// attention as the reference trains (pointdsc-dense-attention, pointdsc-bce-dense-attention).
//
// Inputs: $GMF_BENCH_INPUTS/case_n<N>.pt when set (the reference script's --write-inputs, so both
// sides see the same sets), else the parity fixture's recipe drawn with torch's generator.
// Weights: PointDSC loads the parity fixture's (../shared/data/reference/pointdsc_3dmatch/
// weights.pt, or under $GMF_SHARED_DIR) when present; the other backbones have no reference
// weights here and are initialised as their references do, after torch::manual_seed(0). Their
// test-time cost does not depend on the weights' values except DGR's solver branch (Procrustes
// or the RANSAC safeguard), which is reported (`safeguard` counter).
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "gmf/models/backbone.hpp"
#include "gmf/models/backbones/pointdsc.hpp"
#include "gmf/models/state_dict.hpp"

namespace gmf::bench {

inline const std::vector<std::string> kInferConfigs = {"pointdsc-tiled", "pointdsc-dense",
                                                       "pointcn", "3dregnet", "dgr"};
inline const std::vector<std::string> kTrainConfigs = {"pointdsc",
                                                       "pointdsc-bce",
                                                       "pointdsc-dense-attention",
                                                       "pointdsc-bce-dense-attention",
                                                       "pointcn",
                                                       "3dregnet",
                                                       "dgr"};
// batch × N of the training steps.
inline const std::vector<std::pair<int64_t, int64_t>> kTrainShapes = {{16, 1000}, {4, 500}};

struct BenchSet {
    torch::Tensor src, tgt, corr;  // [B, N, 3], [B, N, 3], [B, N, 6]
    torch::Tensor labels;          // [B, N] float ground-truth inlier mask (the recipe's)
    torch::Tensor T_gt;            // [B, 4, 4] the recipe's motion (DGR's Procrustes loss)
};

// The parity fixture's recipe (its README) at any N: a 3 m cube, a random rigid motion, 10 %
// inliers with 1 cm noise, the outliers uniform in the moved cube.
BenchSet recipe_set(int64_t batch, int64_t n, uint64_t seed);

// The set of batch 1 that inference at N runs on: $GMF_BENCH_INPUTS' case when there is one.
BenchSet bench_set(int64_t n);

torch::Tensor dict_get(const gmf::models::TensorDict& d, const std::string& key,
                       const std::string& path);

gmf::models::BackboneInput bench_input(const BenchSet& s);

// PointDSC with the parity fixture's weights when they are present.
gmf::models::PointDSC pointdsc_model(gmf::models::PointDSCEvaluation evaluation);

// A backbone by configuration name. `dgr` is built from backbones/dgr.hpp directly, as
// make_backbone's factory would (DGROptions::from_config), so the bench does not depend on its
// registration in backbone.cpp.
std::shared_ptr<gmf::models::Backbone> bench_backbone(const std::string& config);

// The Google Benchmark names, which --table's children are selected by.
std::string infer_name(const std::string& config, int64_t n);
std::string train_name(const std::string& config, int64_t batch, int64_t n);

std::vector<std::string> parse_list(const std::string& list);
std::vector<int64_t> parse_sizes(const std::string& list);
std::string flag_value(int argc, char** argv, const std::string& name, const std::string& def);
bool has_flag(int argc, char** argv, const std::string& name);

}  // namespace gmf::bench
