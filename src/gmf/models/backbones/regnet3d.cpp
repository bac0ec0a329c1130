// SPDX-License-Identifier: MIT
#include "gmf/models/backbones/regnet3d.hpp"

#include <string>

#include "gmf/core/error.hpp"

namespace gmf::models {

namespace nn = torch::nn;

namespace {

// 3DRegNet's context normalisation: each row of x [B, R, L] over its L entries, biased variance,
// no affine part (ops.py bn_act with perform_gcn).
torch::Tensor regnet3d_context_norm(const torch::Tensor& x, double eps) {
    return nn::functional::instance_norm(x, nn::functional::InstanceNormFuncOptions().eps(eps));
}

// [ω]× for ω [B, 3] -> [B, 3, 3].
torch::Tensor regnet3d_skew(const torch::Tensor& w) {
    const torch::Tensor z = torch::zeros_like(w.select(1, 0));
    const torch::Tensor w0 = w.select(1, 0), w1 = w.select(1, 1), w2 = w.select(1, 2);
    return torch::stack({z, -w2, w1, w2, z, -w0, -w1, w0, z}, 1).view({-1, 3, 3});
}

}  // namespace

RegNet3DOptions RegNet3DOptions::from_config(const BackboneConfig& config) {
    config.validate();
    RegNet3DOptions o;
    o.in_dim(config.in_dim).num_blocks(config.num_layers).num_channels(config.num_channels);
    o.weighted_svd().inlier_threshold = config.inlier_threshold;
    o.gmf().enabled(config.gmf).fusion1(config.gmf_fusion1).lcpe(config.gmf_lcpe);
    return o;
}

RegNet3DBlockImpl::RegNet3DBlockImpl(int64_t num_channels_, double context_norm_eps)
    : num_channels(num_channels_), eps(context_norm_eps) {
    reset();
}

void RegNet3DBlockImpl::reset() {
    conv1 = register_module("conv1", nn::Conv1d(nn::Conv1dOptions(num_channels, num_channels, 1)));
    bn1 = register_module("bn1", nn::BatchNorm1d(num_channels));
    conv2 = register_module("conv2", nn::Conv1d(nn::Conv1dOptions(num_channels, num_channels, 1)));
    bn2 = register_module("bn2", nn::BatchNorm1d(num_channels));
}

torch::Tensor RegNet3DBlockImpl::forward(const torch::Tensor& x) {
    torch::Tensor y = torch::relu(bn1->forward(regnet3d_context_norm(conv1->forward(x), eps)));
    y = torch::relu(bn2->forward(regnet3d_context_norm(conv2->forward(y), eps)));
    return x + y;
}

torch::Tensor regnet3d_pose_to_transform(const torch::Tensor& pose, const BackboneInput& input) {
    require(pose.dim() == 2 && pose.size(1) == 6,
            "regnet3d_pose_to_transform: pose must be "
            "[B, 6], got ",
            pose.sizes());
    const torch::Tensor R = torch::matrix_exp(regnet3d_skew(pose.narrow(1, 0, 3)));
    // The centring means, recovered from the input so any centring convention is honoured.
    const torch::Tensor mu_p = (input.src - input.corr.narrow(2, 0, 3)).mean(1);  // [B, 3]
    const torch::Tensor mu_q = (input.tgt - input.corr.narrow(2, 3, 3)).mean(1);
    const torch::Tensor t =
        pose.narrow(1, 3, 3) + mu_q - R.matmul(mu_p.unsqueeze(2)).squeeze(2);  // [B, 3]
    const torch::Tensor top = torch::cat({R, t.unsqueeze(2)}, 2);               // [B, 3, 4]
    const torch::Tensor bottom = torch::tensor({0.0f, 0.0f, 0.0f, 1.0f}, pose.options())
                                     .view({1, 1, 4})
                                     .expand({pose.size(0), 1, 4});
    return torch::cat({top, bottom}, 1);
}

RegNet3DImpl::RegNet3DImpl(const RegNet3DOptions& options_) : options(options_) { reset(); }

void RegNet3DImpl::reset() {
    const int64_t c = options.num_channels();
    require(options.in_dim() == 6, "RegNet3DOptions.in_dim = ", options.in_dim(),
            ": must be 6 (the regression head reads the centred src ‖ tgt points)");
    require(options.num_blocks() >= 2, "RegNet3DOptions.num_blocks = ", options.num_blocks(),
            ": must be >= 2 (the 3×3 regression convolution needs 3 pooled rows)");
    require(c >= 3, "RegNet3DOptions.num_channels = ", c, ": must be >= 3");
    require(options.context_norm_eps() > 0,
            "RegNet3DOptions.context_norm_eps = ", options.context_norm_eps(), ": must be > 0");
    require(options.regression_channels() > 0 && options.regression_hidden() > 0,
            "RegNet3DOptions.regression_channels/regression_hidden must be positive");
    options.weighted_svd().validate();

    layer0 = register_module("layer0", nn::Conv1d(nn::Conv1dOptions(options.in_dim(), c, 1)));
    const GMFOptions& gmf = options.gmf();
    register_gmf_image_modules(*this, gmf, &image_encoder, &fusion_layer_1);
    blocks = register_module("blocks", nn::ModuleDict());
    for (int64_t i = 0; i < options.num_blocks(); ++i) {
        blocks->update({{"ResNet_block_" + std::to_string(i),
                         RegNet3DBlock(c, options.context_norm_eps()).ptr()}});
        if (gmf.enabled()) {
            blocks->update({{"fusion_layer_2_" + std::to_string(i),
                             FusionLayer(fusion2_options(gmf, c)).ptr()}});
        }
    }
    link_blocks();
    classification = register_module("classification", nn::Conv1d(nn::Conv1dOptions(c, 1, 1)));
    // 13 pooled rows × C columns → VALID 3×3 convolution with column stride 2.
    const int64_t rows = options.num_blocks() + 1 - 2;
    const int64_t cols = (c - 3) / 2 + 1;
    regression_conv = register_module(
        "regression_conv",
        nn::Conv2d(nn::Conv2dOptions(1, options.regression_channels(), 3).stride({1, 2})));
    regression_fc = register_module(
        "regression_fc",
        nn::Linear(options.regression_channels() * rows * cols, options.regression_hidden()));
    regression_out = register_module("regression_out", nn::Linear(options.regression_hidden(), 6));
    reset_parameters();
}

void RegNet3DImpl::reset_parameters() {
    torch::NoGradGuard no_grad;
    for (const auto& m : modules(/*include_self=*/false)) {
        if (auto* conv = m->as<nn::Conv1d>()) {
            nn::init::xavier_normal_(conv->weight, 1.0);
        } else if (auto* bn = m->as<nn::BatchNorm1d>()) {
            nn::init::ones_(bn->weight);
            nn::init::zeros_(bn->bias);
        }
    }
    nn::init::normal_(regression_out->weight, 0.0, 0.01);
    nn::init::zeros_(regression_out->bias);
    // GMF's layers as the reference's constructor loop (xavier_normal on every Conv1d and Linear);
    // only theirs: the regression FCs keep their own init. LCPE's Conv1d weights were drawn by
    // the loop above already and are drawn again (the same distribution).
    if (fusion_layer_1) xavier_init_fusion_layers(*fusion_layer_1);
    for (auto& f : fusion_layer_2) xavier_init_fusion_layers(*f);
}

void RegNet3DImpl::link_blocks() {
    resnet.clear();
    fusion_layer_2.clear();
    for (int64_t i = 0; i < options.num_blocks(); ++i) {
        const std::string n = std::to_string(i);
        resnet.emplace_back(
            std::dynamic_pointer_cast<RegNet3DBlockImpl>((*blocks)["ResNet_block_" + n]));
        if (options.gmf().enabled()) {
            fusion_layer_2.emplace_back(
                std::dynamic_pointer_cast<FusionLayerImpl>((*blocks)["fusion_layer_2_" + n]));
        }
    }
}

std::shared_ptr<nn::Module> RegNet3DImpl::clone(
    const torch::optional<torch::Device>& device) const {
    auto copy = std::dynamic_pointer_cast<RegNet3DImpl>(Cloneable::clone(device));
    copy->link_blocks();
    return copy;
}

torch::Tensor RegNet3DImpl::image_context(const torch::Tensor& src_image,
                                          const torch::Tensor& tgt_image) {
    return gmf_image_context(image_encoder, fusion_layer_1, src_image, tgt_image, "3DRegNet",
                             "RegNet3DOptions");
}

torch::Tensor RegNet3DImpl::image_context(const BackboneInput& input) {
    return gmf_image_context(image_encoder, fusion_layer_1, input, "3DRegNet", "RegNet3DOptions");
}

BackboneOutput RegNet3DImpl::forward(const BackboneInput& input) {
    input.validate(options.in_dim(), layer0->weight.device(), "3DRegNet");
    torch::Tensor image_feat;  // F_i, once per forward, shared by every block's Fusion-2
    if (options.gmf().enabled()) {
        validate_gmf_images(input, "3DRegNet (GMF)");
        image_feat = image_context(input);
    }
    torch::Tensor feat = layer0->forward(input.corr.permute({0, 2, 1}));
    std::vector<torch::Tensor> pooled = {std::get<0>(feat.max(2))};
    for (size_t i = 0; i < resnet.size(); ++i) {
        feat = resnet[i]->forward(feat);
        if (image_feat.defined()) {
            // Fusion-2 before the pool: in GMF the fused feature replaces F_p for everything
            // downstream (the next block and the classifier take it), so pooling it too gives the
            // regression head the same image-informed features instead of an image-blind
            // side branch; Fusion-2 keeps the identity on feat inside (its residuals).
            feat = fuse_point_features(*fusion_layer_2[i], feat, image_feat);
        }
        pooled.push_back(std::get<0>(feat.max(2)));
    }
    torch::Tensor g = regnet3d_context_norm(torch::stack(pooled, 1), options.context_norm_eps());
    g = torch::relu(regression_conv->forward(g.unsqueeze(1)));  // [B, 8, rows, cols]
    g = torch::relu(regression_fc->forward(g.flatten(1)));
    const torch::Tensor pose = regression_out->forward(g);  // [B, 6]

    BackboneOutput out;
    out.features = feat;
    out.logits = classification->forward(feat).squeeze(1);
    out.T_regressed = regnet3d_pose_to_transform(pose, input);
    return out;
}

InferenceOptions RegNet3DImpl::inference_options() const {
    InferenceOptions o;
    o.regnet3d_solver = options.solver();
    return o;
}

void RegNet3DImpl::configure_inference(const InferenceOptions& o) {
    options.solver(o.regnet3d_solver);
}

torch::Tensor RegNet3DImpl::training_transform(const BackboneInput& input,
                                               const BackboneOutput& out) {
    return options.solver() == RegNet3DSolver::kRegression ? out.T_regressed
                                                           : Backbone::training_transform(input, out);
}

BackboneOutput RegNet3DImpl::infer(const BackboneInput& input) {
    BackboneOutput out = forward(input);
    if (options.solver() == RegNet3DSolver::kWeightedSVD) {
        solve_weighted_svd(input, options.weighted_svd(), &out);
    } else {
        out.T_tgt_src = out.T_regressed;
        label_by_residual(input, options.weighted_svd().inlier_threshold, &out);
    }
    return out;
}

}  // namespace gmf::models
