// SPDX-License-Identifier: MIT
// Per-correspondence statistics of the spatial-compatibility graph β, as extra input channels of
// PointDSC (beyond the paper, issue 16 item 6; PointDSCOptions::graph_features).
//
// Why: an inlier is compatible with every other inlier, an outlier only by chance, so the row of β
// alone ranks inliers. On the campaign's synthetic val pairs (all mutual FPFH matches) a row's
// degree Σ_j β_ij ranks the ground-truth inliers with ROC AUC 0.82 and β's leading eigenvector with
// 0.86, while PointDSC's trained classifier, which sees β only inside its softmax attention, reached
// 0.58 (docs/training.md "Graph features"). Its other input, the raw coordinates, is scrambled by
// the training's random rotations; these two channels are rigid-motion invariant.
//
// Channels, each standardised within its set (zero mean, unit variance over the N rows, so that
// sets of any size and inlier ratio give the network the same scale):
//   0: the degree d_i = Σ_{j≠i} β_ij,
//   1: the leading eigenvector u of β with its diagonal zeroed (power iteration from the all-ones
//      vector; β ≥ 0, so u ≥ 0), as √N u_i.
// Both are then multiplied by GraphFeatureOptions::gain. A set whose channel is constant (no
// compatible pair, or N = 1) gets 0 there.
#pragma once

#include <torch/torch.h>

#include <cstdint>

#include "gmf/models/nn/sparse_attention_function.hpp"

namespace gmf::models {

constexpr int64_t kGraphFeatureChannels = 2;

struct GraphFeatureOptions {
    int64_t power_iterations = 20;  // of the eigenvector; the spectral solver's own use 10
    // Adam moves a weight by about lr per step whatever its gradient's size, so a channel's effect
    // on the output grows by about gain × lr per step. A model started from a checkpoint without
    // these channels (zero columns, training/init_weights.hpp) needed ~10× the steps at gain 1
    // (docs/training.md "Graph features"). Part of the model: changing it changes what a trained
    // model computes.
    double gain = 10.0;
    void validate() const;  // throws InvalidArgument naming the field
};

// From β as a dense [B, N, N] tensor (any device and floating dtype; its diagonal is ignored):
// [B, N, kGraphFeatureChannels] in β's dtype, no gradient.
torch::Tensor graph_features(const torch::Tensor& beta, const GraphFeatureOptions& options = {});

// The same from the β > 0 pattern (CPU): O(nnz · iterations), no N×N tensor; float32.
torch::Tensor graph_features(const SparseCompatibility& beta,
                             const GraphFeatureOptions& options = {});

}  // namespace gmf::models
