// SPDX-License-Identifier: MIT
// What a backbone is built with (spec §3–§4), as plain data without LibTorch: the network's size and
// thresholds, GMF and its variants, and the test-time choices no checkpoint holds. One struct from
// the flags to the backbone: TrainOptions and LearnedEstimatorOptions hold one, make_backbone
// (models/backbone.hpp) takes it, checkpoints store it (training/checkpoint.hpp).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace gmf::models {

// Which transform 3DRegNet's infer() returns.
enum class RegNet3DSolver {
    kRegression,   // the regression head's pose (3DRegNet's own estimate)
    kWeightedSVD,  // weighted Procrustes with the classifier's weights (below)
};

// The paper's concatenation baselines (Table 7; models/texture_concat.hpp): none, [x y z r g b]
// per end point, or image features sampled at both end points' pixels.
enum class TextureConcat { kNone, kRgb, kFeatures };

// The order LCPE's depthwise convolution runs over the correspondences: their index (the paper)
// or the Z-order of the source points (models/gmf/morton_order.hpp; beyond the paper).
enum class LCPEOrder { kIndex, kMorton };

// Every variant with the name flags, option files and checkpoints spell it with, in the order
// the help lists them: the one table per enum that *_from_name, name_of and the command line read.
template <class Enum>
using VariantNames = std::vector<std::pair<std::string, Enum>>;
const VariantNames<RegNet3DSolver>& regnet3d_solver_names();  // regression, svd
const VariantNames<TextureConcat>& texture_concat_names();    // none, rgb, features
const VariantNames<LCPEOrder>& lcpe_order_names();            // index, morton

// A name's variant; nullopt for any other name.
std::optional<RegNet3DSolver> regnet3d_solver_from_name(const std::string& name);
std::optional<TextureConcat> texture_concat_from_name(const std::string& name);
std::optional<LCPEOrder> lcpe_order_from_name(const std::string& name);
std::string name_of(RegNet3DSolver solver);
std::string name_of(TextureConcat mode);
std::string name_of(LCPEOrder order);

// Test-time choices that are not weights (no checkpoint holds them). Each backbone takes the ones
// it has and ignores the rest, so that callers set them without knowing the backbone.
struct InferenceOptions {
    bool dgr_safeguard = true;  // DGR (s.g): RANSAC where the weights' sum is small (dgr.hpp)
    RegNet3DSolver regnet3d_solver = RegNet3DSolver::kRegression;
};

// Dataset-level settings every backbone understands; each maps them to its own options.
struct BackboneConfig {
    int64_t in_dim = 6;              // correspondence input width (src xyz ‖ tgt xyz)
    int64_t num_layers = 12;         // blocks (spec §4)
    int64_t num_channels = 128;      // feature width C_p (spec §4)
    double sigma_d = 0.10;           // β's σ_d, m: 0.10 3DMatch, 1.2 KITTI (spec §4)
    double inlier_threshold = 0.10;  // τ, m: 0.10 3DMatch, 0.6 KITTI (spec §6)
    // GMF on (spec §3): the backbone adds the image encoder, Fusion-1 and its Fusion-2 layers, and
    // its input needs src_image / tgt_image. Only backbones that have the integration accept it.
    bool gmf = false;
    // GMF ablations (paper Table 7, issue 4 item 5), with gmf on: no Fusion-1 (each Fusion-2
    // attends to the target image's tokens directly), no LCPE before the Fusion-2 layers.
    bool gmf_fusion1 = true;
    bool gmf_lcpe = true;
    // The paper's concatenation baselines (Table 7, issue 4 item 5; models/texture_concat.hpp):
    // rgb: [x y z r g b] per end point, a 12-d input; features: ResNet34-layer2 features sampled
    // at both end points' pixels, concatenated to F_p after layer0. Not with gmf.
    TextureConcat texture_concat = TextureConcat::kNone;
    // Beyond the paper (issue 4 item 6), with gmf on: the order LCPE runs in, and a sinusoidal
    // encoding of both pixels added to each Fusion-2's attention queries
    // (models/gmf/pixel_encoding.hpp).
    LCPEOrder gmf_lcpe_order = LCPEOrder::kIndex;
    bool gmf_pixel_pe = false;
    // Beyond the paper (issue 16 item 6), PointDSC only: β's degree and leading eigenvector as two
    // more input channels (models/nn/graph_features.hpp).
    bool graph_features = false;
    // Test-time choices (no checkpoint holds them): make_backbone applies them, and
    // Backbone::configure_inference changes them later.
    InferenceOptions inference;
    void validate() const;           // throws InvalidArgument naming the field
    // Whether the input needs src_image / tgt_image, and src_pixels / tgt_pixels.
    bool needs_images() const { return gmf || texture_concat != TextureConcat::kNone; }
    bool needs_pixels() const { return texture_concat != TextureConcat::kNone || gmf_pixel_pe; }
    // Whether the model has an image encoder: GMF's, or the sampled-features baseline's.
    bool has_image_encoder() const { return gmf || texture_concat == TextureConcat::kFeatures; }
};

}  // namespace gmf::models
