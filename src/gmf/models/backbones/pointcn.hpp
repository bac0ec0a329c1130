// SPDX-License-Identifier: MIT
// `pointcn`: the 3DRegNet the GMF authors plugged GMF into (spec §4): PointDSC's network without
// its NonLocal blocks, i.e. the 6-d centred input → Conv1d(6, 128) → 12 × PointCN block
// [Conv1d + context normalisation (InstanceNorm1d) + BN + ReLU] → classification head
// 128→32→32→1, trained with BCE only. Its transform is the logit-weighted SVD (backbone.hpp).
#pragma once

#include <torch/torch.h>

#include <vector>

#include "gmf/models/backbone.hpp"

namespace gmf::models {

struct PointCNOptions {
    PointCNOptions() = default;
    // Dataset settings: τ of the solver's inlier mask.
    static PointCNOptions from_config(const BackboneConfig& config);

    TORCH_ARG(int64_t, in_dim) = 6;
    TORCH_ARG(int64_t, num_layers) = 12;
    TORCH_ARG(int64_t, num_channels) = 128;
    // Context normalisation in every block: on in GMF's 3DRegNet, off in PointDSC's PointCN.
    TORCH_ARG(bool, context_norm) = true;
    TORCH_ARG(WeightedSVDOptions, solver) = {};
};

// Module names follow PointDSC's encoder minus the NonLocal blocks: `layer0`,
// `blocks.PointCN_layer_i.{0: Conv1d, 1: InstanceNorm1d (no parameters), 2: BN}`,
// `classification.{0, 2, 4}`.
class PointCNImpl : public torch::nn::Cloneable<PointCNImpl>, public Backbone {
   public:
    explicit PointCNImpl(const PointCNOptions& options = {});

    void reset() override;
    // Conv1d weights xavier_normal (gain 1), BN weight 1 / bias 0, as PointDSC's constructor.
    void reset_parameters();

    // features F_p [B, C, N] after the last block, logits [B, N].
    BackboneOutput forward(const BackboneInput& input) override;
    // forward + solve_weighted_svd.
    BackboneOutput infer(const BackboneInput& input) override;
    torch::nn::Module& module() override { return *this; }

    PointCNOptions options;
    torch::nn::Conv1d layer0{nullptr};
    torch::nn::ModuleDict blocks{nullptr};
    std::vector<torch::nn::Sequential> pointcn;       // blocks.PointCN_layer_i
    torch::nn::Sequential classification{nullptr};  // Conv1d 128→32, ReLU, 32→32, ReLU, 32→1
};
TORCH_MODULE(PointCN);

}  // namespace gmf::models
