// SPDX-License-Identifier: MIT
#include "gmf/training/init_weights.hpp"

#include <map>
#include <string_view>

#include "gmf/core/error.hpp"
#include "gmf/models/gmf/fusion_layer.hpp"

namespace gmf::training {

namespace {

// The last dotted component of a module's name ("encoder.blocks.NonLocal_layer_3.fusion_layer_2").
std::string_view last_component(std::string_view name) {
    const auto dot = name.rfind('.');
    return dot == std::string_view::npos ? name : name.substr(dot + 1);
}

// Fusion-1 (image tokens query image tokens) is named fusion_layer_1 (PointDSC, pointcn,
// 3DRegNet) or image_fusion (DGR); every other fusion layer is a Fusion-2 over point features.
bool is_fusion1(std::string_view name) {
    const std::string_view last = last_component(name);
    return last == "fusion_layer_1" || last == "image_fusion";
}

// A first map's weight [C, in, 1] (layer0's, the head's first) of a model whose input has more
// channels than the file's: PointDSC with graph features from a checkpoint without them.
bool is_widened_input(const std::string& key, const torch::Tensor& file, const torch::Tensor& model) {
    if (key != "encoder.layer0.weight" && key != "classification.0.weight") return false;
    return file.dim() == 3 && model.dim() == 3 && file.size(0) == model.size(0) &&
           file.size(2) == model.size(2) && file.size(1) < model.size(1) &&
           file.scalar_type() == model.scalar_type();
}

}  // namespace

bool is_gmf_only_key(const std::string& key) {
    for (const char* part : {"image_encoder.", "img_encoder.", "fusion_layer_", "image_fusion.",
                             "perceiver_io."}) {
        if (key.find(part) != std::string::npos) return true;
    }
    return false;
}

InitFromWeightsResult init_from_weights(torch::nn::Module& model,
                                        const models::TensorDict& weights,
                                        const std::string& source) {
    InitFromWeightsResult result;
    std::map<std::string, const torch::Tensor*> given;
    for (const auto& [key, tensor] : weights) given.emplace(key, &tensor);
    // The file's weights plus the model's own for the GMF parts the file lacks; the strict loader
    // then refuses unexpected keys, shapes and dtypes by name.
    models::TensorDict merged = weights;
    for (const auto& [key, tensor] : models::state_dict(model)) {
        if (given.count(key)) {
            ++result.loaded;
            const torch::Tensor& file = *given.at(key);
            if (is_widened_input(key, file, tensor)) {
                // A first map with input channels the file's model did not have: they start at
                // zero, so the model computes what the file's did until training moves them.
                torch::Tensor wide = torch::zeros_like(tensor);
                wide.narrow(1, 0, file.size(1)).copy_(file);
                for (auto& entry : merged) {
                    if (entry.first == key) entry.second = wide;
                }
                ++result.widened_inputs;
            }
        } else if (is_gmf_only_key(key)) {
            merged.emplace_back(key, tensor);
            ++result.kept_fresh;
        } else {
            throw FormatError(source + ": does not match the model: missing key '" + key +
                              "', which is not a GMF part (the file is another backbone or width)");
        }
    }
    models::load_state_dict(model, merged, source);
    if (result.kept_fresh == 0) return result;
    // Only the Fusion-2 layers the file has nothing of: a GMF checkpoint that left out its frozen
    // encoder keeps its trained layers.
    const auto in_file = [&given](const std::string& prefix) {
        const auto it = given.lower_bound(prefix);
        return it != given.end() && it->first.compare(0, prefix.size(), prefix) == 0;
    };
    for (const auto& item : model.named_modules()) {
        const std::string& name = item.key();
        auto* fusion = dynamic_cast<models::FusionLayerImpl*>(item.value().get());
        if (fusion && !is_fusion1(name) && !in_file(name + ".")) {
            fusion->start_as_identity();
            ++result.fusion2_identity;
        }
    }
    return result;
}

}  // namespace gmf::training
