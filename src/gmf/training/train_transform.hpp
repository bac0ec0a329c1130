// SPDX-License-Identifier: MIT
// The transform each backbone's transformation loss (spec §5) differentiates through, in training
// mode: PointDSC's train-time hypothesis (seeds = the top seed_ratio·N logits instead of NMS, k
// feature neighbours, local spectral matching, weighted SVD per seed, the hypothesis with most
// inliers, no post-refinement: the reference's training path); 3DRegNet's regressed pose when
// that is its solver; otherwise the logit-weighted SVD (backbone.hpp).
#pragma once

#include <torch/torch.h>

#include "gmf/models/backbone.hpp"

namespace gmf::training {

// T [B, 4, 4] from the output of backbone.forward(input), differentiable.
torch::Tensor training_transform(models::Backbone& backbone, const models::BackboneInput& input,
                                 const models::BackboneOutput& out);

// DGR: Σ of its clipped weights per set [B] (DGRImpl::weights, detached), which decides the sets
// its Procrustes loss counts. Undefined for the other backbones.
torch::Tensor training_weight_sum(models::Backbone& backbone, const models::BackboneOutput& out);

}  // namespace gmf::training
