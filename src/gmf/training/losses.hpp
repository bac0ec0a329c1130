// SPDX-License-Identifier: MIT
// The training losses of spec §5 and 3DRegNet's regression loss, each a function, and their
// weighted sum. Weights select the terms, so the paper's loss study (BCE, BCE+SM, BCE+T,
// BCE+SM+T) is a change of LossWeights (`gmf train --w-sm 1 --w-t 1`).
#pragma once

#include <torch/torch.h>

#include <limits>
#include <string>

#include "gmf/models/backbone.hpp"
#include "gmf/training/loss_weights.hpp"

namespace gmf::training {

// Binary cross-entropy of inlier logits [B, N] against labels [B, N] (1 = inlier). Plain: the
// mean over all B·N entries (PointDSC's default, `balanced` false). Balanced (3DRegNet's form):
// per set 0.5·mean over inliers + 0.5·mean over outliers (each count at least 1), then the mean
// over the batch.
// `weights` [B, N], when defined, weigh each entry's BCE (a weighted mean in the balanced form).
torch::Tensor classification_loss(const torch::Tensor& logits, const torch::Tensor& labels,
                                  bool balanced = false, const torch::Tensor& weights = {});

// Spectral-matching loss: MSE between the feature similarity M [B, N, N] and
// 1[i and j both inliers] with a zero diagonal (M's diagonal is zero too), over all entries.
torch::Tensor spectral_matching_loss(const torch::Tensor& M, const torch::Tensor& labels);

// Transformation loss: per set the mean of ‖T p − q‖² over its ground-truth inliers (a set
// without inliers contributes 0), then the mean over the batch. T [B, 4, 4], src/tgt [B, N, 3]
// in metres, so the loss is in m².
torch::Tensor transformation_loss(const torch::Tensor& T, const torch::Tensor& src,
                                  const torch::Tensor& tgt, const torch::Tensor& labels);

// DGR's Procrustes loss (its trainer's form): per set the rotation angle between T and T_gt in
// radians (acos of the clamped cosine, ±0.999999 as the reference) + trans_weight · ‖t − t_gt‖ in
// m, averaged over the sets whose weight sum exceeds min_weight_sum (10 in DGR: fewer would make
// a degenerate Procrustes); 0 when no set qualifies. T, T_gt [B, 4, 4]; weight_sum [B].
torch::Tensor procrustes_loss(const torch::Tensor& T, const torch::Tensor& T_gt,
                              const torch::Tensor& weight_sum, double trans_weight = 1.0,
                              double min_weight_sum = 10.0);

// 3DRegNet's regression loss (its default L1 form): per set the mean of ‖T̂ p − q‖ (not
// squared) over the ground-truth inliers, then the mean over the batch, in m. The reference sums
// over every correspondence; restricting it to inliers keeps the outliers (90% with FPFH) from
// pulling the pose.
torch::Tensor regression_loss(const torch::Tensor& T_regressed, const torch::Tensor& src,
                              const torch::Tensor& tgt, const torch::Tensor& labels);

// Every term that has a weight > 0 (the others are not computed and stay NaN).
struct LossTerms {
    torch::Tensor total;  // Σ weight · term, differentiable
    double classification = std::numeric_limits<double>::quiet_NaN();
    double spectral_matching = std::numeric_limits<double>::quiet_NaN();
    double transformation = std::numeric_limits<double>::quiet_NaN();
    double regression = std::numeric_limits<double>::quiet_NaN();
};

// The weighted sum for one batch. `T` is the transform the transformation loss differentiates
// through (models::Backbone::training_transform), needed only when weights.transformation > 0. The
// transformation term is each backbone's reference form: the inlier residual above, except for
// dgr, whose term is procrustes_loss against T_gt (the batch's ground truth) over the sets whose
// `weight_sum` (Σ of DGR's own clipped weights per set, Backbone::training_weight_sum) passes; both are needed then. Throws InvalidArgument when a weighted
// term's input is missing (e.g. SM on a backbone without M). `hard_negatives` [B, N] (1 = a hard
// negative, TrainingBatch::hard_negatives) is needed when weights.hard_negative > 0.
LossTerms compute_losses(const models::BackboneOutput& out, const torch::Tensor& T,
                         const models::BackboneInput& input, const torch::Tensor& labels,
                         const LossWeights& weights, const std::string& model,
                         const torch::Tensor& T_gt = {}, const torch::Tensor& weight_sum = {},
                         const torch::Tensor& hard_negatives = {});

}  // namespace gmf::training
