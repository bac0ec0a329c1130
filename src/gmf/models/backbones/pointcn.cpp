// SPDX-License-Identifier: MIT
#include "gmf/models/backbones/pointcn.hpp"

#include <string>

#include "gmf/core/error.hpp"

namespace gmf::models {

namespace nn = torch::nn;

PointCNOptions PointCNOptions::from_config(const BackboneConfig& config) {
    config.validate();
    PointCNOptions o;
    o.in_dim(config.in_dim).num_layers(config.num_layers).num_channels(config.num_channels);
    o.solver().inlier_threshold = config.inlier_threshold;
    return o;
}

PointCNImpl::PointCNImpl(const PointCNOptions& options_) : options(options_) { reset(); }

void PointCNImpl::reset() {
    const int64_t c = options.num_channels();
    TORCH_CHECK(options.in_dim() > 0, "PointCNOptions.in_dim = ", options.in_dim(),
                ": must be positive");
    TORCH_CHECK(options.num_layers() > 0, "PointCNOptions.num_layers = ", options.num_layers(),
                ": must be positive");
    TORCH_CHECK(c > 0, "PointCNOptions.num_channels = ", c, ": must be positive");
    options.solver().validate();
    layer0 = register_module("layer0", nn::Conv1d(nn::Conv1dOptions(options.in_dim(), c, 1)));
    blocks = register_module("blocks", nn::ModuleDict());
    pointcn.clear();
    for (int64_t i = 0; i < options.num_layers(); ++i) {
        nn::Sequential block(nn::Conv1d(nn::Conv1dOptions(c, c, 1)));
        // Context normalisation: each channel of each set over its N correspondences. Kept as
        // an identity slot when off, so the BN index (checkpoint key) does not move.
        if (options.context_norm()) {
            block->push_back(nn::InstanceNorm1d(nn::InstanceNorm1dOptions(c)));
        } else {
            block->push_back(nn::Identity());
        }
        block->push_back(nn::BatchNorm1d(c));
        block->push_back(nn::ReLU());
        pointcn.push_back(block);
        blocks->update({{"PointCN_layer_" + std::to_string(i), block.ptr()}});
    }
    classification = register_module(
        "classification", nn::Sequential(nn::Conv1d(nn::Conv1dOptions(c, 32, 1)), nn::ReLU(),
                                         nn::Conv1d(nn::Conv1dOptions(32, 32, 1)), nn::ReLU(),
                                         nn::Conv1d(nn::Conv1dOptions(32, 1, 1))));
    reset_parameters();
}

void PointCNImpl::reset_parameters() {
    torch::NoGradGuard no_grad;
    for (const auto& m : modules(/*include_self=*/false)) {
        if (auto* conv = m->as<nn::Conv1d>()) {
            nn::init::xavier_normal_(conv->weight, 1.0);
        } else if (auto* bn = m->as<nn::BatchNorm1d>()) {
            nn::init::ones_(bn->weight);
            nn::init::zeros_(bn->bias);
        }
    }
}

BackboneOutput PointCNImpl::forward(const BackboneInput& input) {
    input.validate(options.in_dim());
    if (input.src.device() != layer0->weight.device()) {
        throw InvalidArgument("PointCN: input on " + input.src.device().str() + ", model on " +
                              layer0->weight.device().str() + " (move one with .to())");
    }
    torch::Tensor feat = layer0->forward(input.corr.permute({0, 2, 1}));
    for (auto& block : pointcn) feat = block->forward(feat);
    BackboneOutput out;
    out.features = feat;
    out.logits = classification->forward(feat).squeeze(1);
    return out;
}

BackboneOutput PointCNImpl::infer(const BackboneInput& input) {
    BackboneOutput out = forward(input);
    solve_weighted_svd(input, options.solver(), &out);
    return out;
}

}  // namespace gmf::models
