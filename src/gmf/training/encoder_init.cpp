// SPDX-License-Identifier: MIT
#include "gmf/training/encoder_init.hpp"

#include <string>

#include "gmf/core/error.hpp"

namespace gmf::training {

std::vector<models::ImageEncoderImpl*> find_image_encoders(torch::nn::Module& model) {
    std::vector<models::ImageEncoderImpl*> out;
    for (const auto& m : model.modules(/*include_self=*/true)) {
        if (auto* e = dynamic_cast<models::ImageEncoderImpl*>(m.get())) out.push_back(e);
    }
    return out;
}

std::size_t image_encoder_trunk_start(const std::string& key) {
    for (const char* marker : {"image_encoder.backbone.", "img_encoder.backbone."}) {
        const auto at = key.find(marker);
        if (at != std::string::npos) return at + std::string(marker).size();
    }
    return std::string::npos;
}

models::TensorDict read_image_encoder_weights(const std::filesystem::path& path) {
    models::TensorDict all = models::read_resnet_weights(path);
    // A gmf model names its trunk `<…>image_encoder.backbone.` (DGR: `img_encoder`); the first
    // such prefix is the encoder, and only its keys are kept.
    std::string prefix;
    for (const auto& [key, tensor] : all) {
        const std::size_t start = image_encoder_trunk_start(key);
        if (start != std::string::npos) {
            prefix = key.substr(0, start);
            break;
        }
    }
    if (prefix.empty()) return all;
    models::TensorDict trunk;
    for (const auto& [key, tensor] : all) {
        if (key.compare(0, prefix.size(), prefix) == 0) {
            trunk.emplace_back(key.substr(prefix.size()), tensor);
        }
    }
    return trunk;
}

void init_image_encoders(torch::nn::Module& model, const EncoderInitOptions& options) {
    if (options.weights.empty() && !options.freeze) return;
    const auto encoders = find_image_encoders(model);
    if (encoders.empty()) {
        throw InvalidArgument(std::string(options.weights.empty() ? "--freeze-image-encoder"
                                                                  : "--image-encoder-weights") +
                              ": this model has no image encoder (it needs --gmf on or "
                              "--texture-concat features)");
    }
    models::TensorDict weights;
    if (!options.weights.empty()) weights = read_image_encoder_weights(options.weights);
    for (auto* e : encoders) {
        if (!options.weights.empty()) {
            models::load_resnet_weights(*e->backbone, weights, options.weights.string());
        }
        e->options.frozen(options.freeze);
        e->apply_frozen();
        e->train(e->is_training());  // a frozen trunk's BatchNorms go to eval mode now
    }
}

}  // namespace gmf::training
