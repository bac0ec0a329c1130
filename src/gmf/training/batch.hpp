// SPDX-License-Identifier: MIT
// Prepared pairs -> tensors (spec §5): each pair of a batch sampled to the same number of
// correspondences, augmented, labelled (inlier iff ‖T_gt p − q‖ < τ) and centred.
#pragma once

#include <torch/torch.h>

#include <cstddef>
#include <vector>

#include "gmf/core/rng.hpp"
#include "gmf/models/backbone.hpp"
#include "gmf/training/augment.hpp"
#include "gmf/training/hard_negatives.hpp"
#include "gmf/training/image_cache.hpp"
#include "gmf/training/image_token_cache.hpp"
#include "gmf/training/pair_cache.hpp"

namespace gmf::training {

struct TrainingBatch {
    models::BackboneInput input;  // [B, N, 6] corr, [B, N, 3] src / tgt, float32
    torch::Tensor labels;         // [B, N] float32, 1 = inlier
    torch::Tensor T_gt;           // [B, 4, 4] float32, after augmentation
    std::vector<bool> swapped;    // per set: the augmentation exchanged source and target
    // [B, N] float32, 1 = a hard negative (training/hard_negatives.hpp); undefined unless
    // attach_hard_negatives filled it.
    torch::Tensor hard_negatives;
};

// `n` indices into a set of `size` correspondences, ascending (the set's order survives, spec §3):
// distinct when size >= n, else every index once plus n − size drawn with replacement (a set
// needs N rows in a batch; the reference samples keypoints with replacement too).
std::vector<std::size_t> sample_with_fill(std::size_t size, std::size_t n, Rng& rng);

// `n` indices into a pair's correspondences, ascending, with at least ceil(min_inlier_ratio · n)
// ground-truth inliers (‖T_gt p − q‖ < τ) where the pair has that many, the rest outliers; a pair
// whose own ratio already reaches the floor, or that has no inlier, is sampled as
// sample_with_fill does. Why: at FPFH's 2–5% inliers the classifiers without PointDSC's pairwise
// attention (pointcn, 3dregnet, dgr) first learn "everything is an outlier" and stay there within
// a CPU budget; a raised floor is a curriculum (train at 30%, then `--init` at the natural ratio).
std::vector<std::size_t> sample_with_inlier_floor(const PairSample& pair, std::size_t n,
                                                  double min_inlier_ratio, double inlier_threshold,
                                                  Rng& rng);

// The cameras of a pair's two views (ImageCache::camera), for the end points' pixels.
struct PairCameras {
    ViewCamera src;  // fragment j's view
    ViewCamera tgt;  // fragment i's view
};

// One batch from `pairs` (each sampled to num_correspondences, with sample_with_inlier_floor when
// min_inlier_ratio > 0, then augment_set): all random
// draws come from `rng`, pair by pair, so a seed gives the same batch. τ in metres.
// `cameras`, when given (one per pair), also fills input.src_pixels / tgt_pixels
// (models/pixel_projection.hpp): each end point is projected in its fragment's frame *before* the
// augmentation moves it, and the pixels are exchanged with the clouds. It draws nothing, so the
// batch is otherwise the same as without it.
TrainingBatch make_batch(const std::vector<const PairSample*>& pairs,
                         std::size_t num_correspondences, const AugmentOptions& augment,
                         double inlier_threshold, Rng& rng,
                         const std::vector<PairCameras>* cameras = nullptr,
                         double min_inlier_ratio = 0.0);

// GMF: fills batch->input.src_image / tgt_image [B, 3, H, W] with the pairs' views from `images`,
// exchanged where the augmentation exchanged the clouds. IoError naming the pair when one has no
// view. With an image augmentation (not none), one view of each pair, chosen with equal odds, is
// perturbed (the paper perturbs one image of a pair); draws from `rng` only then.
// With `tokens` (a frozen encoder's cache) it fills batch->input.{src,tgt}_image_tokens instead
// and leaves the images undefined: a view from the file comes from the cache, a perturbed one
// is encoded on the spot. Same draws either way.
void attach_images(TrainingBatch* batch, const std::vector<const PairSample*>& pairs,
                   ImageCache& images, const data::ImagePerturbation& augment = {},
                   Rng* rng = nullptr, ImageTokenCache* tokens = nullptr);

// Fills batch->hard_negatives from each set's correspondences as the batch holds them (after the
// augmentation, against its T_gt): a rigid motion of a set changes no hypothesis' inliers, so this
// is the set's hard negatives. Returns how many sets had any. Draws nothing.
std::size_t attach_hard_negatives(TrainingBatch* batch, const HardNegativeOptions& options);

// Ground-truth labels of one set: ‖T p − q‖ < τ, as a [1, N] float32 tensor.
torch::Tensor inlier_label_tensor(const Correspondences& c, const Eigen::Matrix4d& T_tgt_src,
                                  double inlier_threshold);

}  // namespace gmf::training
