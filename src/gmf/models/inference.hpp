// SPDX-License-Identifier: MIT
// A trained backbone as an estimator (docs/design.md "Exposing an algorithm"): correspondences in,
// estimators::RegistrationResult out, so that validation, `gmf evaluate` and `gmf register` treat
// learned and classical methods alike.
#pragma once

#include <torch/torch.h>

#include "gmf/core/correspondences.hpp"
#include "gmf/core/pair_views.hpp"
#include "gmf/estimators/registration_result.hpp"
#include "gmf/models/backbone.hpp"

namespace gmf::models {

// Sets LibTorch's intra-op thread count for a scope and restores the previous one, so a library
// call with its own `threads` option leaves the process as it found it. n <= 0: no change.
class ScopedTorchThreads {
   public:
    explicit ScopedTorchThreads(int n);
    ~ScopedTorchThreads();
    ScopedTorchThreads(const ScopedTorchThreads&) = delete;
    ScopedTorchThreads& operator=(const ScopedTorchThreads&) = delete;

   private:
    int previous_ = 0;
};

// Set b of an infer() output: T (float64), the solver's inlier mask, valid/reason.
estimators::RegistrationResult to_registration_result(const models::BackboneOutput& out,
                                                      int64_t b = 0);

// backbone.infer() on one set under eval() + NoGradGuard, on the model's device. Fewer than 3
// correspondences give valid = false (no rigid transform), not an error; non-finite coordinates
// throw InvalidArgument. A GMF backbone also takes the pair's views, preprocessed
// ([3, H, W] or [1, 3, H, W] float in [0, 1], e.g. ImageCache::get); others leave them undefined.
// The views' cameras, when given (both or neither), give each end point's pixel
// (BackboneInput::src_pixels / tgt_pixels; models/pixel_projection.hpp), which the texture
// baselines and GMF's pixel encoding read; such a model without them is an InvalidArgument that
// says so.
estimators::RegistrationResult infer_correspondences(models::Backbone& backbone,
                                                     const Correspondences& c,
                                                     const torch::Tensor& src_image = {},
                                                     const torch::Tensor& tgt_image = {},
                                                     const ViewCamera* src_camera = nullptr,
                                                     const ViewCamera* tgt_camera = nullptr);

}  // namespace gmf::models
