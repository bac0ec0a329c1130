// SPDX-License-Identifier: MIT
// The models a study compares, by name: found in ExperimentOptions::models (or an earlier --train
// of the same OUT), or trained now within ExperimentOptions::train. Implemented with LibTorch
// (model_variants_torch.cpp, in gmf::torch).
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "gmf/experiments/experiment_options.hpp"

namespace gmf::training {
struct TrainOptions;
}  // namespace gmf::training
namespace gmf::models {
enum class RegNet3DSolver;  // models/backbone.hpp
}  // namespace gmf::models

namespace gmf::experiments {

struct ModelVariant {
    std::string name;                  // file stem in `models`, e.g. "pointdsc+gmf-no-lcpe"
    std::vector<std::string> aliases;  // other stems that are the same model (e.g. "pointdsc")
    std::string backbone;
    // Applied on TrainOptions::for_model(backbone) when it has to be trained.
    std::function<void(training::TrainOptions&)> configure;
};

// The plain backbone (Wo) and its GMF form (W), as `generalization` and the robustness studies
// use them.
ModelVariant plain_variant(const std::string& backbone);
ModelVariant gmf_variant(const std::string& backbone);

// The variant's weights: MODELS/<name>.pt or MODELS/<name>/best.pt (then its aliases), an earlier
// --train's OUT/models/<name>/best.pt, or trained now when options.train.enabled; empty when none.
// A run folder whose run stopped early is used with a line on stderr saying so; with --train, an
// interrupted run of this OUT is continued instead.
std::filesystem::path resolve_variant(const ExperimentOptions& options, const ModelVariant& variant);

// Every variant resolved, or IoError listing the missing ones and how to get them.
std::vector<std::filesystem::path> require_variants(const ExperimentOptions& options,
                                                    const std::vector<ModelVariant>& variants);

}  // namespace gmf::experiments
