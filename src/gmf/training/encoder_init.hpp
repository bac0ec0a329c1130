// SPDX-License-Identifier: MIT
// `gmf train --image-encoder-weights FILE [--freeze-image-encoder]`: the ResNet34 of a GMF model
// (or of the [xyz ‖ features] baseline) started from given weights, and optionally frozen. The
// paper starts it from ImageNet; gmf cannot download those, so FILE is what the user has: a
// torchvision resnet34 file (TorchScript or plain dict, models/gmf/image_encoder.hpp), or the
// encoder of another gmf model (a `gmf train` checkpoint or a shipped model) — e.g. the encoder
// GMF-PointDSC learned, reused by another backbone. Frozen, the encoder costs a forward only: a
// GMF training step then costs a fraction of one that trains it.
#pragma once

#include <torch/torch.h>

#include <filesystem>
#include <string>
#include <vector>

#include "gmf/models/gmf/image_encoder.hpp"
#include "gmf/models/state_dict.hpp"

namespace gmf::training {

// Every image encoder inside `model` (one per GMF or texture-feature backbone), in module order.
std::vector<models::ImageEncoderImpl*> find_image_encoders(torch::nn::Module& model);

// Where the trunk's own name starts in a gmf model's key (after `…image_encoder.backbone.`, DGR:
// `…img_encoder.backbone.`), or std::string::npos when the key is not an image encoder's.
std::size_t image_encoder_trunk_start(const std::string& key);

// The trunk weights in `path` with torchvision's names. A file whose keys hold a gmf encoder
// (`…image_encoder.backbone.conv1.weight`, DGR's `…img_encoder.backbone.…`) gives that encoder's
// weights, its prefix removed; any other file is read as a torchvision resnet34
// (models::read_resnet_weights: TorchScript, or a plain dict, with the OrderedDict hint).
// IoError / FormatError naming the file.
models::TensorDict read_image_encoder_weights(const std::filesystem::path& path);

struct EncoderInitOptions {
    std::filesystem::path weights;  // empty: keep the encoders' own (fresh or loaded) weights
    bool freeze = false;            // no gradient, BatchNorms in eval mode (ImageEncoderOptions)
};

// Applies `options` to every encoder of `model`. InvalidArgument when `model` has no image
// encoder (GMF off and no feature concatenation) but options ask for something; FormatError
// naming the file for missing or unexpected trunk keys (models::load_resnet_weights).
void init_image_encoders(torch::nn::Module& model, const EncoderInitOptions& options);

}  // namespace gmf::training
