// SPDX-License-Identifier: MIT
// The structure-backbone interface (issue 3 item 1, spec §4). A backbone maps a batch of
// correspondence sets to per-correspondence features F_p (where GMF plugs in), inlier logits, and
// a transform from its own solver. Backbones are chosen by name (`--model pointdsc|...`).
#pragma once

#include <torch/torch.h>

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "gmf/core/correspondences.hpp"
#include "gmf/models/backbone_config.hpp"

namespace gmf::models {

struct BackboneInput {
    torch::Tensor corr;  // [B, N, 6] src xyz ‖ tgt xyz, centred by the pair mean (spec §4)
    torch::Tensor src;   // [B, N, 3] source end points p_i, m
    torch::Tensor tgt;   // [B, N, 3] target end points q_i, m
    torch::Tensor descriptors;  // optional [B, N, D]; undefined when unused
    // GMF (spec §3): the source and target views, [B, 3, H, W] float32 in [0, 1] (see
    // models/gmf/image_preprocessing.hpp), on the device of src. Undefined when GMF is off;
    // backbones with GMF on check them (validate_gmf_images in models/gmf/gmf.hpp).
    torch::Tensor src_image;
    torch::Tensor tgt_image;
    // GMF with a frozen image encoder: the encoder's tokens of the two views, [B, h·w, C_i]
    // float32, computed once per view by the caller (training/image_token_cache.hpp) instead of
    // per step. When both are defined the backbone uses them and needs no images; a trainable
    // encoder refuses them while autograd records (no gradient would reach it).
    torch::Tensor src_image_tokens;
    torch::Tensor tgt_image_tokens;
    // Each end point's pixel in its view (models/pixel_projection.hpp): [B, N, 2] float32
    // normalised coordinates (grid_sample, align_corners = false), kPixelOutside where the view
    // did not see it. Needed by the texture baselines and GMF's pixel encoding
    // (BackboneConfig::needs_pixels); computed from the points *before* any augmentation moves
    // them out of their camera's frame, and exchanged with the clouds. Undefined otherwise.
    torch::Tensor src_pixels;
    torch::Tensor tgt_pixels;

    // corr = (src ‖ tgt) − its mean over N, as the reference data loaders centre it. float32.
    static BackboneInput from_points(const torch::Tensor& src, const torch::Tensor& tgt);
    // One set (B = 1) from gmf::Correspondences, float32 on `device`.
    static BackboneInput from_correspondences(const Correspondences& c,
                                              torch::Device device = torch::kCPU);

    // Throws InvalidArgument naming the field when a shape, dtype or device disagrees, when
    // corr is not [B, N, corr_dim] or a value is not finite.
    void validate(int64_t corr_dim) const;
    // The same, and the input on `model_device` (the model's parameters'); `who` names the model.
    void validate(int64_t corr_dim, const torch::Device& model_device, const std::string& who) const;

    int64_t batch_size() const { return src.size(0); }
    int64_t num_corr() const { return src.size(1); }
};

// Why a solver gave no transform for one set (valid = false: too few correspondences, ...).
struct SolverStatus {
    bool valid = true;
    std::string reason;  // empty when valid
};

struct BackboneOutput {
    torch::Tensor features;  // F_p [B, C, N], the per-correspondence features (spec §4)
    torch::Tensor logits;    // [B, N] inlier logits, before any sigmoid
    // Backbones trained with the spectral-matching loss (spec §5) fill this in training mode:
    // [B, N, N] feature similarity M (PointDSC). Undefined otherwise.
    torch::Tensor similarity;
    // Backbones that regress the pose themselves (3DRegNet) fill this in forward(): [B, 4, 4],
    // differentiable, in the input's frame (q ≈ R p + t). Undefined otherwise.
    torch::Tensor T_regressed;
    // Filled by infer() only (undefined after forward()):
    torch::Tensor T_tgt_src;           // [B, 4, 4] the solver's transform, q ≈ R p + t
    torch::Tensor inlier_mask;         // [B, N] bool, the solver's inlier labels
    std::vector<SolverStatus> status;  // per set; an invalid set has T = identity
};

class Backbone {
   public:
    virtual ~Backbone() = default;
    // The network: features and logits (training and GMF use this).
    virtual BackboneOutput forward(const BackboneInput& input) = 0;
    // The network plus the backbone's own solver (test time; call under eval() + NoGradGuard).
    virtual BackboneOutput infer(const BackboneInput& input) = 0;
    // The torch module: parameters, train()/eval(), to(device), state_dict loading.
    virtual torch::nn::Module& module() = 0;

    // The options above as this backbone holds them (its own fields; the others at their
    // defaults), and setting them.
    virtual InferenceOptions inference_options() const { return {}; }
    virtual void configure_inference(const InferenceOptions& /*options*/) {}

    // Training (spec §5). The transform T [B, 4, 4] that the transformation loss differentiates
    // through, from forward(input)'s output: by default the logit-weighted SVD
    // (weighted_svd_transform below); PointDSC its train-time hypothesis, 3DRegNet its regressed
    // pose when that is its solver, DGR its own weighting's Procrustes.
    virtual torch::Tensor training_transform(const BackboneInput& input,
                                             const BackboneOutput& out);
    // Σ of the weights per set [B] that decides which sets the Procrustes loss counts (DGR's
    // clipped weights, detached); undefined for backbones whose loss counts every set.
    virtual torch::Tensor training_weight_sum(const BackboneOutput& /*out*/) { return {}; }
};

// The solver of backbones whose logits are inlier weights (pointcn, 3dregnet; spec §4, issue 3):
// w = relu(tanh(logit)), 3DRegNet's weighting, so a correspondence the classifier rejects
// (logit ≤ 0) gets no weight; then weighted Procrustes; labels ‖T p − q‖ < τ.
struct WeightedSVDOptions {
    double inlier_threshold = 0.10;  // τ, m: the inlier mask (spec §6)
    int64_t min_support = 3;         // fewer correspondences with w > 0 than this: no transform
    void validate() const;           // throws InvalidArgument naming the field
};

// relu(tanh(logits)), differentiable: [B, N] -> [B, N].
torch::Tensor inlier_weights(const torch::Tensor& logits);

// Weighted Procrustes of input.src onto input.tgt with inlier_weights(logits), differentiable
// (the transformation loss trains through it), float32: [B, 4, 4].
torch::Tensor weighted_svd_transform(const BackboneInput& input, const torch::Tensor& logits);

// Test time: fills out->T_tgt_src [B, 4, 4] (solved in float64, returned as float32),
// inlier_mask [B, N] and status from out->logits. A set with too little support gets the
// identity and valid = false with the reason.
void solve_weighted_svd(const BackboneInput& input, const WeightedSVDOptions& options,
                        BackboneOutput* out);

// infer()'s mask and status for a transform the backbone made itself (3DRegNet's regression):
// inlier_mask = ‖T p − q‖ < τ; a non-finite T becomes the identity with valid = false.
void label_by_residual(const BackboneInput& input, double inlier_threshold, BackboneOutput* out);

using BackboneFactory = std::function<std::shared_ptr<Backbone>(const BackboneConfig&)>;

// A new backbone with fresh (reference-initialised) weights. Throws InvalidArgument listing the
// known names when `name` is unknown.
std::shared_ptr<Backbone> make_backbone(const std::string& name, const BackboneConfig& config = {});

// Known names, sorted.
std::vector<std::string> backbone_names();

// Adds or replaces a backbone (built-ins are listed in backbone.cpp; this is for extensions).
void register_backbone(const std::string& name, BackboneFactory factory);

}  // namespace gmf::models
