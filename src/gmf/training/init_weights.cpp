// SPDX-License-Identifier: MIT
#include "gmf/training/init_weights.hpp"

#include <map>
#include <set>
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
    models::TensorDict merged;
    for (const auto& [key, tensor] : models::state_dict(model)) {
        const auto it = given.find(key);
        if (it != given.end()) {
            merged.emplace_back(key, *it->second);
            ++result.loaded;
        } else if (is_gmf_only_key(key)) {
            merged.emplace_back(key, tensor);
            ++result.kept_fresh;
        } else {
            // Not a GMF part: let the strict loader name what is missing.
            merged.emplace_back(key, torch::Tensor());
        }
    }
    if (result.kept_fresh == 0) {
        models::load_state_dict(model, weights, source);
        return result;
    }
    for (const auto& [key, tensor] : merged) {
        if (!tensor.defined()) {
            throw FormatError(source + ": does not match the model: missing key '" + key +
                              "', which is not a GMF part (the file is another backbone or width)");
        }
    }
    // Unexpected keys here; shapes and dtypes in the strict loader, given the file's keys plus the
    // fresh ones.
    std::set<std::string> known;
    for (const auto& m : merged) known.insert(m.first);
    for (const auto& [key, tensor] : weights) {
        if (!known.count(key)) {
            throw FormatError(source + ": does not match the model: unexpected key '" + key + "'");
        }
    }
    models::load_state_dict(model, merged, source);
    // Only the Fusion-2 layers the file has nothing of: a GMF checkpoint that left out its frozen
    // encoder keeps its trained layers.
    const auto in_file = [&weights](const std::string& prefix) {
        for (const auto& item : weights) {
            if (item.first.compare(0, prefix.size(), prefix) == 0) return true;
        }
        return false;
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
