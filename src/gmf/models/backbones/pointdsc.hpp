// SPDX-License-Identifier: MIT
// PointDSC (Bai et al. 2021), 3DMatch configuration (spec §4): the 6-d centred input →
// Conv1d(6, 128) → 12 × [PointCN (Conv1d + BN + ReLU); NonLocalBlock with β-weighted attention] →
// classification head 128→32→32→1, and the test-time seed solver (pointdsc_solver.hpp).
// Module names are the reference's, so its state_dict loads strictly (models/state_dict.hpp).
// With options.gmf().enabled() it is GMF-PointDSC (spec §3–§4, reference XiaoshuiHuang/GMF,
// GMF_PointDSC at 72e51f7): the encoder also owns image_encoder (ResNet34 to layer2) and
// fusion_layer_1, every NonLocal block a fusion_layer_2, and the input needs both images.
#pragma once

#include <torch/torch.h>

#include <memory>
#include <vector>

#include "gmf/models/backbone.hpp"
#include "gmf/models/backbones/pointdsc_solver.hpp"
#include "gmf/models/gmf/gmf.hpp"
#include "gmf/models/nn/graph_features.hpp"
#include "gmf/models/nn/nonlocal_block.hpp"
#include "gmf/models/texture_concat.hpp"

namespace gmf::models {

struct NonLocalNetOptions {
    NonLocalNetOptions(int64_t in_dim, int64_t num_layers, int64_t num_channels)
        : in_dim_(in_dim), num_layers_(num_layers), num_channels_(num_channels) {}
    TORCH_ARG(int64_t, in_dim);        // 6: src xyz ‖ tgt xyz
    TORCH_ARG(int64_t, num_layers);    // 12 in the released 3DMatch model
    TORCH_ARG(int64_t, num_channels);  // 128
    TORCH_ARG(GMFOptions, gmf) = {};   // enabled: image encoder, Fusion-1, Fusion-2 per block
    // kFeatures builds `texture` (models/texture_concat.hpp), applied after layer0. (kRgb only
    // widens in_dim, which the caller sets.)
    TORCH_ARG(TextureConcat, texture) = TextureConcat::kNone;
    // Beyond the paper (issue 16 item 6): β's per-row degree and leading eigenvector, standardised
    // per set (nn/graph_features.hpp), appended as kGraphFeatureChannels more channels to layer0's
    // input and to the classification head's (after the blocks, so that the head reads them
    // directly). Off: the paper's PointDSC. They come from the same β the attention uses (dense,
    // sparse or, when tiled, a sparse copy built for them).
    TORCH_ARG(bool, graph_features) = false;
    TORCH_ARG(GraphFeatureOptions, graph_feature_options) = {};
};

// PointDSC's encoder (reference name `encoder`): layer0, then blocks.PointCN_layer_i and
// blocks.NonLocal_layer_i alternating; with GMF also image_encoder and fusion_layer_1.
class NonLocalNetImpl : public torch::nn::Cloneable<NonLocalNetImpl> {
   public:
    explicit NonLocalNetImpl(const NonLocalNetOptions& options);

    void reset() override;
    // Cloneable's deep copy, with `pointcn` and `nonlocal` pointing into the copy's `blocks`
    // (cloning a ModuleDict replaces its elements, which would leave the vectors stale).
    std::shared_ptr<torch::nn::Module> clone(
        const torch::optional<torch::Device>& device = torch::nullopt) const override;

    // corr [B, in_dim, N], compatibility β [B, N, N] -> features [B, C, N]. image_context: F_i
    // [B, M, C_i] from image_context() (GMF only; required with GMF on).
    // extras: the Fusion-2 variants (fusion_layer.hpp); texture: TextureFeatures::sample's
    // [B, 256, N] (kFeatures only). Undefined = the paper's network.
    torch::Tensor forward(const torch::Tensor& corr, const torch::Tensor& compatibility,
                          const torch::Tensor& image_context = {},
                          const FusionQueryExtras& extras = {},
                          const torch::Tensor& texture_features = {});
    // The same with the tiled attention (inference only, CPU; tiled_attention.hpp).
    torch::Tensor forward(const torch::Tensor& corr, const CompatibilityGraph& compatibility,
                          const torch::Tensor& image_context = {},
                          const FusionQueryExtras& extras = {},
                          const torch::Tensor& texture_features = {});
    // The same with the exact sparse attention and its backward (training; CPU float32;
    // sparse_attention_function.hpp).
    torch::Tensor forward(const torch::Tensor& corr, const SparseCompatibility& compatibility,
                          const torch::Tensor& image_context = {},
                          const FusionQueryExtras& extras = {},
                          const torch::Tensor& texture_features = {});

    // GMF: F_i = Fusion1(source tokens, queries = target tokens), [B, M, C_i]; images
    // [B, 3, H, W]. Computed once per pair and shared by the 12 Fusion-2s.
    torch::Tensor image_context(const torch::Tensor& src_image, const torch::Tensor& tgt_image);
    // The same from a backbone input: its precomputed image tokens when it has them.
    torch::Tensor image_context(const BackboneInput& input);

    NonLocalNetOptions options;
    torch::nn::ModuleDict blocks{nullptr};
    torch::nn::Conv1d layer0{nullptr};
    ImageEncoder image_encoder{nullptr};         // GMF only (reference: encoder.image_encoder)
    FusionLayer fusion_layer_1{nullptr};         // GMF only (reference: encoder.fusion_layer_1)
    TextureFeatures texture{nullptr};            // texture "features" baseline only
    std::vector<torch::nn::Sequential> pointcn;  // blocks.PointCN_layer_i: Conv1d, BN, ReLU
    std::vector<NonLocalBlock> nonlocal;         // blocks.NonLocal_layer_i

   private:
    void link_blocks();  // fills pointcn / nonlocal from blocks
    template <class Compatibility>
    torch::Tensor run_blocks(const torch::Tensor& corr, const Compatibility& compatibility,
                             const torch::Tensor& image_context, const FusionQueryExtras& extras,
                             const torch::Tensor& texture_features);
    torch::Tensor first_features(const torch::Tensor& corr, const torch::Tensor& texture_features);
};
TORCH_MODULE(NonLocalNet);

// How the N×N stages are evaluated (compatibility β, the NonLocal attention, the solver's NMS):
// kDense is the reference's form (N×N tensors, autograd; O(N²) memory), kTiled the memory-bounded
// one (row tiles, the exact sparse attention; CPU inference only), kAuto picks kTiled on the CPU
// when no gradient is recorded (torch::NoGradGuard / InferenceMode) and kDense otherwise, where
// on the CPU the attention then runs sparse with its backward (PointDSCOptions::sparse_training).
enum class PointDSCEvaluation { kAuto, kDense, kTiled };

struct PointDSCOptions {
    PointDSCOptions() = default;
    // Dataset settings: σ_d, τ (and the NMS radius = τ, as the reference's test scripts set it).
    static PointDSCOptions from_config(const BackboneConfig& config);

    TORCH_ARG(int64_t, in_dim) = 6;
    TORCH_ARG(int64_t, num_layers) = 12;
    TORCH_ARG(int64_t, num_channels) = 128;
    TORCH_ARG(double, sigma_d) = 0.10;  // m, initial `sigma_spat` (fixed; 1.2 on KITTI)
    TORCH_ARG(double, sigma) = 1.0;     // initial learnable feature-similarity σ (spec §4)
    TORCH_ARG(SeedSolverOptions, solver) = {};
    TORCH_ARG(PointDSCEvaluation, evaluation) = PointDSCEvaluation::kAuto;
    TORCH_ARG(CompatibilityTiling, tiling) = {};  // tile sizes of the kTiled form
    // kAuto with gradients recorded on the CPU (training): the NonLocal attention goes through the
    // exact sparse autograd Function (sparse_attention_function.hpp), which visits only the β > 0
    // entries forward and backward and equals the dense form to float rounding (values and
    // gradients; tests/models/nn/sparse_attention_function_test.cpp). β itself, the SM loss's M and
    // kDense (the reference's form) stay dense; false: the N×N softmax, as the reference trains.
    TORCH_ARG(bool, sparse_training) = true;
    // GMF-PointDSC when enabled (both images then required in BackboneInput). Fusion-2 does not
    // depend on β, so the dense and the tiled forms both take it.
    TORCH_ARG(GMFOptions, gmf) = {};
    // The paper's concatenation baselines (models/texture_concat.hpp); kNone = PointDSC.
    TORCH_ARG(TextureConcat, texture) = TextureConcat::kNone;
    // Beyond the paper (issue 16 item 6): β's per-row degree and leading eigenvector, standardised
    // per set (nn/graph_features.hpp), appended as kGraphFeatureChannels more channels to layer0's
    // input and to the classification head's (after the blocks, so that the head reads them
    // directly). Off: the paper's PointDSC. They come from the same β the attention uses (dense,
    // sparse or, when tiled, a sparse copy built for them).
    TORCH_ARG(bool, graph_features) = false;
    TORCH_ARG(GraphFeatureOptions, graph_feature_options) = {};
};

// Everything inference computes, for tests and diagnostics.
struct PointDSCInference {
    torch::Tensor compatibility;                      // β [B, N, N] (kDense; else undefined)
    SparseCompatibility sparse;                       // β > 0 in CSR (sparse training; else empty)
    std::shared_ptr<const CompatibilityGraph> graph;  // β in row tiles (kTiled; null when dense)
    torch::Tensor image_context;                      // GMF's F_i [B, M, C_i] (undefined off)
    torch::Tensor features;                           // F_p [B, C, N]
    torch::Tensor normed_features;                    // [B, N, C] L2-normalised rows of F_p
    torch::Tensor logits;                             // [B, N]
    torch::Tensor graph_features;                     // [B, 2, N] (graph_features on; else undefined)
    std::vector<SeedSolution> sets;                   // one per batch item

    // features, logits, final transform, the reference's labels (before post-refinement).
    BackboneOutput output() const;
};

class PointDSCImpl : public torch::nn::Cloneable<PointDSCImpl>, public Backbone {
   public:
    explicit PointDSCImpl(const PointDSCOptions& options = {});

    void reset() override;
    // Conv1d (and, with GMF, Linear) weights xavier_normal (gain 1), BatchNorm1d weight 1 / bias
    // 0, as the reference constructors; the ResNet keeps torchvision's init.
    void reset_parameters();

    BackboneOutput forward(const BackboneInput& input) override;
    BackboneOutput infer(const BackboneInput& input) override;
    // The reference's training path (pointdsc_training_transform.cpp): seeds = the top
    // seed_ratio·N logits instead of NMS, k feature neighbours, local spectral matching, weighted
    // SVD per seed, the hypothesis with most inliers, no post-refinement.
    torch::Tensor training_transform(const BackboneInput& input,
                                     const BackboneOutput& out) override;
    PointDSCInference infer_detailed(const BackboneInput& input);
    torch::nn::Module& module() override { return *this; }

    // β from the end points (no gradient: the reference treats it as data), [B, N, N].
    torch::Tensor compatibility(const BackboneInput& input);
    // The same β in row tiles (options.tiling()), without the N×N matrix.
    CompatibilityGraph compatibility_graph(const BackboneInput& input);
    // Whether forward/infer on this input take the tiled form (options.evaluation()).
    bool uses_tiled(const BackboneInput& input) const;
    // Whether forward on this input attends through the exact sparse Function (sparse_training).
    bool uses_sparse_training(const BackboneInput& input) const;

    PointDSCOptions options;
    torch::Tensor sigma;       // [1] learnable σ of the feature similarity
    torch::Tensor sigma_spat;  // [1] σ_d, registered as a frozen parameter like the reference
    NonLocalNet encoder{nullptr};
    torch::nn::Sequential classification{nullptr};  // Conv1d 128(+2)→32, ReLU, 32→32, ReLU, 32→1

   private:
    // The network on validated input; src_dist gets the [B, N, N] source distances (undefined
    // when tiled: the solver then computes them row by row).
    PointDSCInference run_network(const BackboneInput& input, torch::Tensor* src_dist);
};
TORCH_MODULE(PointDSC);

}  // namespace gmf::models
