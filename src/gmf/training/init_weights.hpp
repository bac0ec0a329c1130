// SPDX-License-Identifier: MIT
// `gmf train --init FILE`: a new run starts from a checkpoint's weights instead of fresh ones.
//
// The same architecture loads strictly (every key and shape). A checkpoint of the plain backbone
// (Wo, GMF off) may also start the GMF form (W) of the same backbone and width: the keys they share
// load, and what only W has (the image encoder, Fusion-1, the Fusion-2 layers) keeps its fresh
// weights — except that every Fusion-2 layer the file has nothing of starts as the identity on its
// queries (its residual
// branches' last maps zeroed: FusionLayerImpl::start_as_identity). The W model then starts with
// exactly the Wo model's outputs, so a W run from Wo weights begins where Wo stands and anything it
// gains comes from what the images add (issue 16 item 4: the W arm of the campaign). The zeroed maps
// still get gradients (their inputs are not zero), so training moves them off zero at once.
// Likewise a checkpoint without PointDSC's graph features may start a model with them: layer0's
// and the head's first weights get zero columns for the new input channels
// (models/nn/graph_features.hpp), so again the run starts at the file's outputs.
#pragma once

#include <torch/torch.h>

#include <cstddef>
#include <string>

#include "gmf/models/state_dict.hpp"

namespace gmf::training {

struct InitFromWeightsResult {
    std::size_t loaded = 0;           // tensors copied from the file
    std::size_t kept_fresh = 0;       // tensors of GMF parts the file does not have (a GMF
                                      // checkpoint may leave its frozen encoder out)
    std::size_t fusion2_identity = 0; // Fusion-2 layers started as the identity
    std::size_t widened_inputs = 0;   // first maps given more input channels (PointDSC's graph
                                      // features: layer0 and the head), the new ones zero
    bool plain_into_gmf() const { return fusion2_identity > 0; }
};

// Whether a state_dict key belongs to a GMF part a plain backbone does not have: the image
// encoder, Fusion-1 or a Fusion-2 layer (any backbone's names: models/gmf/fusion_layer.hpp).
bool is_gmf_only_key(const std::string& key);

// Loads `weights` into `model` as described above. FormatError naming `source` for an unexpected
// key, a shape or dtype mismatch, or a missing key that is not a GMF part.
InitFromWeightsResult init_from_weights(torch::nn::Module& model,
                                        const models::TensorDict& weights,
                                        const std::string& source);

}  // namespace gmf::training
