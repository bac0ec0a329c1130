// SPDX-License-Identifier: MIT
// Deep Global Registration (Choy, Dong & Koltun 2020) without MinkowskiEngine (spec §4, issue 3
// item 4): each correspondence (p, q) becomes the 6-D voxel floor(p / v) ⊕ floor(q / v) with one
// input feature 1; the 6-D sparse ResUNetBN2C (sparse/resunet.hpp) gives one logit per voxel,
// sliced back to the correspondences; weights w = sigmoid(logit), set to 0 below 0.05; weighted
// Procrustes in double precision gives T. The safeguard "DGR (s.g)" runs RANSAC instead when
// Σw < max(200, 0.05·N) (reference: core/deep_global_registration.py, register()).
// With options.gmf().enabled() it is GMF-DGR (spec §3–§4; XiaoshuiHuang/GMF,
// GMF_DeepGlobalRegistration_fcgf/model/resunet_new.py): the images' F_i (image encoder +
// Fusion-1) and a Fusion-2 that replaces the features of the stride-8 bottleneck, set by set;
// the input then needs src_image and tgt_image. docs/dgr.md, "GMF".
#pragma once

#include <torch/torch.h>

#include <Eigen/Core>
#include <string>
#include <vector>

#include "gmf/estimators/ransac.hpp"
#include "gmf/models/backbone.hpp"
#include "gmf/models/gmf/gmf.hpp"
#include "gmf/models/sparse/resunet.hpp"

namespace gmf::models {

struct DGROptions {
    DGROptions();
    // τ from the dataset; the voxel size v = τ / 2, which is DGR's pairing on both of its
    // datasets (3DMatch v 0.05 m, τ 0.10 m; KITTI v 0.3 m, τ 0.6 m), and RANSAC uses 2v = τ.
    static DGROptions from_config(const BackboneConfig& config);
    void validate() const;  // throws InvalidArgument naming the field

    TORCH_ARG(sparse::ResUNetOptions, network) = {};  // ResUNetBN2C, 6-D, 1 -> 1 (spec §4)
    TORCH_ARG(double, voxel_size) = 0.05;             // v, m (scripts/train_3dmatch.sh)
    // Several correspondences in one 6-D voxel share its logit; their input features (all 1)
    // combine by this rule.
    TORCH_ARG(sparse::FeatureRule, feature_rule) = sparse::FeatureRule::kAverage;
    TORCH_ARG(double, clip_weight) = 0.05;  // w < this -> 0 (config clip_weight_thresh)
    TORCH_ARG(bool, safeguard) = true;      // DGR (s.g)
    TORCH_ARG(double, safeguard_min_weight_sum) = 200.0;  // max(200, 0.05·N) in register()
    TORCH_ARG(double, safeguard_weight_fraction) = 0.05;
    // The safeguard: the reference calls Open3D's RANSAC on the correspondences with distance
    // 2v and 80000 as its iteration argument; here gmf's RANSAC (estimators/ransac.hpp).
    TORCH_ARG(estimators::RANSACOptions, ransac);
    TORCH_ARG(double, inlier_probability) = 0.5;  // inlier_mask: w > this (the reference's eval)
    // GMF-DGR when enabled: the inlier model also owns img_encoder, image_fusion (Fusion-1) and
    // perceiver_io (Fusion-2 at the bottleneck; sparse/resunet.hpp). dim_head is Fusion-2's: the
    // reference sets latent_dim = CHANNELS[4] (the bottleneck width, 2C) and cross_dim_head =
    // CHANNELS[4] / 2 = C, so 128 for ResUNetBN2C (C = 128, the default here) and from_config
    // sets C for a network of width C. Fusion-1 keeps the reference's 64 for every C.
    TORCH_ARG(GMFOptions, gmf) = {};
};

// How one set was solved.
struct DGRSolution {
    Eigen::Matrix4d T_tgt_src = Eigen::Matrix4d::Identity();
    double weight_sum = 0;        // Σw after clipping
    double weight_threshold = 0;  // max(200, 0.05·N)
    bool used_safeguard = false;  // RANSAC gave T
    bool valid = false;
    std::string reason;  // why valid is false, empty otherwise
};

// Everything forward computes, for GMF and tests.
struct DGRForward {
    torch::Tensor logits;           // [B, N]
    torch::Tensor features;         // [B, C, N] decoder features (tr_channels[0] = 64) per corr.
    sparse::ResUNetOutput network;  // the voxel-level outputs, bottleneck included
    torch::Tensor image_context;    // GMF's F_i [B, M_i, C_i] (undefined with GMF off)
    torch::Tensor inverse;          // [B·N] voxel of each correspondence (batch-major)
    int64_t num_voxels = 0;         // M, 6-D voxels over the batch
};

class DGRImpl : public torch::nn::Cloneable<DGRImpl>, public Backbone {
   public:
    explicit DGRImpl(const DGROptions& options = {});

    void reset() override;

    BackboneOutput forward(const BackboneInput& input) override;
    // forward + solve; T [B, 4, 4] float32 on the input's device, inlier_mask = w > 0.5.
    BackboneOutput infer(const BackboneInput& input) override;
    torch::nn::Module& module() override { return *this; }
    // The safeguard is its one inference option. Training: its own weighting (weights(), clipped)
    // through the float64 Procrustes, as its trainer, and those weights' sum per set.
    InferenceOptions inference_options() const override;
    void configure_inference(const InferenceOptions& options) override;
    torch::Tensor training_transform(const BackboneInput& input,
                                     const BackboneOutput& out) override;
    torch::Tensor training_weight_sum(const BackboneOutput& out) override;

    // The batch is one sparse tensor (batch index = set), so batch norm sees all sets, as in the
    // reference's training. `hook` replaces the stride-8 bottleneck features; with GMF on it gets
    // them after Fusion-2 (validate_gmf_images first: both images are required).
    DGRForward forward_detailed(const BackboneInput& input,
                                const sparse::BottleneckHook& hook = nullptr);
    // Weights from logits [B, N] and the per-set solution: Procrustes or the safeguard.
    std::vector<DGRSolution> solve(const BackboneInput& input, const torch::Tensor& logits) const;
    // sigmoid(logits) with values below clip_weight set to 0; differentiable where kept.
    torch::Tensor weights(const torch::Tensor& logits) const;

    DGROptions options;
    sparse::ResUNet inlier_model{nullptr};  // the reference's attribute; its state_dict_inlier
};
TORCH_MODULE(DGR);

// The reference trainer's weighted Procrustes as a differentiable torch function (for DGR's
// Procrustes loss): src, tgt [N, 3], w [N] >= 0 -> T [4, 4], with the SVD in float64 and the
// rotation kept proper. Gradients flow to w. Throws InvalidArgument on bad shapes.
torch::Tensor weighted_procrustes_torch(const torch::Tensor& src, const torch::Tensor& tgt,
                                        const torch::Tensor& w);

}  // namespace gmf::models
