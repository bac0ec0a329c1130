// SPDX-License-Identifier: MIT
// `pointcn`: the 3DRegNet the GMF authors plugged GMF into (spec §4): PointDSC's network without
// its NonLocal blocks, i.e. the 6-d centred input → Conv1d(6, 128) → 12 × PointCN block
// [Conv1d + context normalisation (InstanceNorm1d) + BN + ReLU] → classification head
// 128→32→32→1, trained with BCE only. Its transform is the logit-weighted SVD (backbone.hpp).
// With options.gmf().enabled() it is GMF-3DRegNet (spec §3–§4): the model also owns the image
// encoder (ResNet34 to layer2) and Fusion-1, and a Fusion-2 with LCPE follows each PointCN block,
// feat = Fusion2(F_i, block(feat)), F_i = Fusion1(images) computed once per forward; the input then
// needs both images. With GMF off nothing of this is built (same keys, same outputs).
#pragma once

#include <torch/torch.h>

#include <memory>
#include <vector>

#include "gmf/models/backbone.hpp"
#include "gmf/models/gmf/gmf.hpp"
#include "gmf/models/texture_concat.hpp"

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
    // GMF-3DRegNet when enabled: image encoder, Fusion-1, a Fusion-2 after every block.
    TORCH_ARG(GMFOptions, gmf) = {};
    // The paper's concatenation baselines (models/texture_concat.hpp): kRgb makes layer0
    // Conv1d(in_dim + 6, C); kFeatures builds `texture`, applied after layer0. kNone = PointCN.
    TORCH_ARG(TextureConcat, texture) = TextureConcat::kNone;
};

// Module names follow PointDSC's encoder minus the NonLocal blocks: `layer0`,
// `blocks.PointCN_layer_i.{0: Conv1d, 1: InstanceNorm1d (no parameters), 2: BN}`,
// `classification.{0, 2, 4}`.
// GMF's modules: the reference GMF repository (XiaoshuiHuang/GMF at 72e51f7) publishes only
// GMF_PointDSC and GMF_DeepGlobalRegistration, not its 3DRegNet, so these names are chosen parallel
// to GMF_PointDSC's (encoder.image_encoder, encoder.fusion_layer_1, and the fusion_layer_2 of each
// NonLocal block): `image_encoder`, `fusion_layer_1`, and `blocks.fusion_layer_2_i` next to
// `blocks.PointCN_layer_i` (the slot PointDSC's NonLocal_layer_i holds), each a FusionLayer with
// the reference's inner names (fusion_layer.hpp).
class PointCNImpl : public torch::nn::Cloneable<PointCNImpl>, public Backbone {
   public:
    explicit PointCNImpl(const PointCNOptions& options = {});

    void reset() override;
    // Conv1d weights xavier_normal (gain 1), BN weight 1 / bias 0, as PointDSC's constructor;
    // GMF's fusion layers as the reference initialises them (xavier_init_fusion_layers), the
    // ResNet keeps torchvision's init.
    void reset_parameters();
    // Cloneable's deep copy, with `pointcn` and `fusion_layer_2` pointing into the copy's
    // `blocks` (cloning a ModuleDict replaces its elements, which would leave the vectors stale).
    std::shared_ptr<torch::nn::Module> clone(
        const torch::optional<torch::Device>& device = torch::nullopt) const override;

    // features F_p [B, C, N] after the last block (with GMF: after its Fusion-2), logits [B, N].
    BackboneOutput forward(const BackboneInput& input) override;
    // forward + solve_weighted_svd.
    BackboneOutput infer(const BackboneInput& input) override;
    torch::nn::Module& module() override { return *this; }

    // GMF: F_i = Fusion1(source tokens, queries = target tokens), [B, M, C_i]; images
    // [B, 3, H, W]. InvalidArgument when GMF is off.
    torch::Tensor image_context(const torch::Tensor& src_image, const torch::Tensor& tgt_image);
    // The same from a backbone input: its precomputed image tokens when it has them.
    torch::Tensor image_context(const BackboneInput& input);

    PointCNOptions options;
    torch::nn::Conv1d layer0{nullptr};
    ImageEncoder image_encoder{nullptr};  // GMF only
    FusionLayer fusion_layer_1{nullptr};  // GMF only
    TextureFeatures texture{nullptr};     // texture "features" baseline only
    torch::nn::ModuleDict blocks{nullptr};
    std::vector<torch::nn::Sequential> pointcn;  // blocks.PointCN_layer_i
    std::vector<FusionLayer> fusion_layer_2;     // blocks.fusion_layer_2_i (GMF only; else empty)
    torch::nn::Sequential classification{nullptr};  // Conv1d 128→32, ReLU, 32→32, ReLU, 32→1

   private:
    void link_blocks();  // fills pointcn / fusion_layer_2 from blocks
};
TORCH_MODULE(PointCN);

}  // namespace gmf::models
