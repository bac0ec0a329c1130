// SPDX-License-Identifier: MIT
// `3dregnet`: the original 3DRegNet (Pais et al. 2020; spec §4), facts from its TensorFlow code:
// the 6-d centred input → Conv1d(6, 128) → 12 ResNet blocks, each two × [Conv1d 1×1 + context
// normalisation + BN + ReLU] plus the identity → a classification logit (Conv1d 128→1); and the
// regression head: the max over the correspondences after the first layer and after each block
// (13 × 128), context-normalised per row → Conv2d(1, 8, 3×3, stride (1, 2)) + ReLU → FC 256 +
// ReLU → FC 6 = rotation (so(3) vector, R = exp([ω]×)) ‖ translation. Trained with
// classification + regression loss (training/losses.hpp).
// With options.gmf().enabled() (spec §3–§4): the model also owns the image encoder (ResNet34 to
// layer2) and Fusion-1, and a Fusion-2 with LCPE follows each ResNet block, before that block's
// max-pool: feat = Fusion2(F_i, block(feat)), F_i = Fusion1(images) once per forward, so both the
// classifier and the regression head see fused features. The input then needs both images. With
// GMF off nothing of this is built (same keys, same outputs).
#pragma once

#include <torch/torch.h>

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "gmf/models/backbone.hpp"
#include "gmf/models/gmf/gmf.hpp"

namespace gmf::models {

struct RegNet3DOptions {
    RegNet3DOptions() = default;
    // Dataset settings: τ of the inlier mask.
    static RegNet3DOptions from_config(const BackboneConfig& config);

    TORCH_ARG(int64_t, in_dim) = 6;
    TORCH_ARG(int64_t, num_blocks) = 12;    // net_depth
    TORCH_ARG(int64_t, num_channels) = 128;  // net_nchannel
    TORCH_ARG(double, context_norm_eps) = 1e-3;  // the reference's var_eps
    TORCH_ARG(int64_t, regression_channels) = 8;  // the 3×3 convolution's output channels
    TORCH_ARG(int64_t, regression_hidden) = 256;  // nb_fc
    TORCH_ARG(RegNet3DSolver, solver) = RegNet3DSolver::kRegression;
    TORCH_ARG(WeightedSVDOptions, weighted_svd) = {};  // τ; min_support for kWeightedSVD
    // GMF when enabled: image encoder, Fusion-1, a Fusion-2 after every ResNet block.
    TORCH_ARG(GMFOptions, gmf) = {};
};

// One ResNet block (`conv1`, `bn1`, `conv2`, `bn2`): x + f(f(x)), f = ReLU ∘ BN ∘ CN ∘ Conv.
class RegNet3DBlockImpl : public torch::nn::Cloneable<RegNet3DBlockImpl> {
   public:
    RegNet3DBlockImpl(int64_t num_channels, double context_norm_eps);
    void reset() override;
    torch::Tensor forward(const torch::Tensor& x);  // [B, C, N] -> [B, C, N]

    int64_t num_channels;
    double eps;
    torch::nn::Conv1d conv1{nullptr}, conv2{nullptr};
    torch::nn::BatchNorm1d bn1{nullptr}, bn2{nullptr};
};
TORCH_MODULE(RegNet3DBlock);

// The regression output as a transform in the input's frame: the head predicts the pose of the
// centred clouds (that is what the network sees), q − μ_q = R (p − μ_p) + t_c, so
// t = t_c + μ_q − R μ_p with μ the means the input was centred by. pose [B, 6] -> [B, 4, 4].
torch::Tensor regnet3d_pose_to_transform(const torch::Tensor& pose, const BackboneInput& input);

// GMF's module names: the reference GMF repository (XiaoshuiHuang/GMF at 72e51f7) has no 3DRegNet
// model, so they are chosen parallel to GMF_PointDSC's: `image_encoder`, `fusion_layer_1`, and
// `blocks.fusion_layer_2_i` next to `blocks.ResNet_block_i`, each a FusionLayer with the
// reference's inner names (fusion_layer.hpp).
class RegNet3DImpl : public torch::nn::Cloneable<RegNet3DImpl>, public Backbone {
   public:
    explicit RegNet3DImpl(const RegNet3DOptions& options = {});

    void reset() override;
    // Conv1d weights xavier_normal (gain 1), BN 1 / 0; the last FC small (std 0.01, bias 0) so
    // training starts near the identity pose; GMF's fusion layers as the reference initialises
    // them (xavier_init_fusion_layers), the ResNet keeps torchvision's init.
    void reset_parameters();
    // Cloneable's deep copy, with `resnet` and `fusion_layer_2` pointing into the copy's `blocks`
    // (cloning a ModuleDict replaces its elements, which would leave the vectors stale).
    std::shared_ptr<torch::nn::Module> clone(
        const torch::optional<torch::Device>& device = torch::nullopt) const override;

    // features [B, C, N] of the last block, logits [B, N], T_regressed [B, 4, 4].
    BackboneOutput forward(const BackboneInput& input) override;
    // forward + the solver of options.solver.
    BackboneOutput infer(const BackboneInput& input) override;
    torch::nn::Module& module() override { return *this; }
    // The solver is its one inference option; the regressed pose is also what the
    // transformation loss trains through when it is the solver.
    InferenceOptions inference_options() const override;
    void configure_inference(const InferenceOptions& options) override;
    torch::Tensor training_transform(const BackboneInput& input,
                                     const BackboneOutput& out) override;

    // GMF: F_i = Fusion1(source tokens, queries = target tokens), [B, M, C_i]; images
    // [B, 3, H, W]. InvalidArgument when GMF is off.
    torch::Tensor image_context(const torch::Tensor& src_image, const torch::Tensor& tgt_image);
    // The same from a backbone input: its precomputed image tokens when it has them.
    torch::Tensor image_context(const BackboneInput& input);

    RegNet3DOptions options;
    torch::nn::Conv1d layer0{nullptr};
    ImageEncoder image_encoder{nullptr};    // GMF only
    FusionLayer fusion_layer_1{nullptr};    // GMF only
    torch::nn::ModuleDict blocks{nullptr};  // blocks.ResNet_block_i (+ blocks.fusion_layer_2_i)
    std::vector<RegNet3DBlock> resnet;
    std::vector<FusionLayer> fusion_layer_2;  // GMF only; else empty
    torch::nn::Conv1d classification{nullptr};  // 128 → 1
    torch::nn::Conv2d regression_conv{nullptr};
    torch::nn::Linear regression_fc{nullptr};
    torch::nn::Linear regression_out{nullptr};  // 6 = ω (3) ‖ t_c (3)

   private:
    void link_blocks();  // fills resnet / fusion_layer_2 from blocks
};
TORCH_MODULE(RegNet3D);

}  // namespace gmf::models
