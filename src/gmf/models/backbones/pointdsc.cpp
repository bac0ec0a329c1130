// SPDX-License-Identifier: MIT
#include "gmf/models/backbones/pointdsc.hpp"

#include <string>

#include "gmf/core/error.hpp"
#include "gmf/models/nn/geometry.hpp"

namespace gmf::models {

namespace nn = torch::nn;

NonLocalNetImpl::NonLocalNetImpl(const NonLocalNetOptions& options_) : options(options_) {
    reset();
}

void NonLocalNetImpl::reset() {
    const int64_t c = options.num_channels();
    require(options.in_dim() > 0, "NonLocalNetOptions.in_dim = ", options.in_dim(),
            ": must be positive");
    require(options.num_layers() > 0, "NonLocalNetOptions.num_layers = ", options.num_layers(),
            ": must be positive");
    // The reference assigns `blocks` before `layer0`, which fixes the state_dict order; GMF's
    // image_encoder and fusion_layer_1 come after layer0.
    blocks = register_module("blocks", nn::ModuleDict());
    layer0 = register_module("layer0", nn::Conv1d(nn::Conv1dOptions(options.in_dim(), c, 1)));
    const GMFOptions& gmf = options.gmf();
    register_gmf_image_modules(*this, gmf, &image_encoder, &fusion_layer_1);
    texture = nullptr;
    if (options.texture() == TextureConcat::kFeatures) {
        texture = register_module("texture", TextureFeatures(c));
    }
    for (int64_t i = 0; i < options.num_layers(); ++i) {
        blocks->update(
            {{"PointCN_layer_" + std::to_string(i),
              nn::Sequential(nn::Conv1d(nn::Conv1dOptions(c, c, 1)), nn::BatchNorm1d(c), nn::ReLU())
                  .ptr()},
             {"NonLocal_layer_" + std::to_string(i),
              NonLocalBlock(NonLocalBlockOptions(c).gmf(gmf)).ptr()}});
    }
    link_blocks();
}

void NonLocalNetImpl::link_blocks() {
    pointcn.clear();
    nonlocal.clear();
    for (int64_t i = 0; i < options.num_layers(); ++i) {
        const std::string n = std::to_string(i);
        pointcn.emplace_back(
            std::dynamic_pointer_cast<nn::SequentialImpl>((*blocks)["PointCN_layer_" + n]));
        nonlocal.emplace_back(
            std::dynamic_pointer_cast<NonLocalBlockImpl>((*blocks)["NonLocal_layer_" + n]));
    }
}

std::shared_ptr<nn::Module> NonLocalNetImpl::clone(
    const torch::optional<torch::Device>& device) const {
    auto copy = std::dynamic_pointer_cast<NonLocalNetImpl>(Cloneable::clone(device));
    copy->link_blocks();
    return copy;
}

torch::Tensor NonLocalNetImpl::image_context(const torch::Tensor& src_image,
                                             const torch::Tensor& tgt_image) {
    return gmf_image_context(image_encoder, fusion_layer_1, src_image, tgt_image, "NonLocalNet",
                             "NonLocalNetOptions");
}

torch::Tensor NonLocalNetImpl::image_context(const BackboneInput& input) {
    return gmf_image_context(image_encoder, fusion_layer_1, input, "NonLocalNet",
                             "NonLocalNetOptions");
}

torch::Tensor NonLocalNetImpl::first_features(const torch::Tensor& corr,
                                              const torch::Tensor& texture_features) {
    torch::Tensor feat = layer0->forward(corr);
    if (texture) {
        if (!texture_features.defined()) {
            throw InvalidArgument("NonLocalNet: the texture features baseline needs its samples");
        }
        feat = texture->fuse(feat, texture_features);
    }
    return feat;
}

template <class Compatibility>
torch::Tensor NonLocalNetImpl::run_blocks(const torch::Tensor& corr,
                                          const Compatibility& compatibility,
                                          const torch::Tensor& image_context,
                                          const FusionQueryExtras& extras,
                                          const torch::Tensor& texture_features) {
    torch::Tensor feat = first_features(corr, texture_features);
    for (size_t i = 0; i < pointcn.size(); ++i) {
        feat = pointcn[i]->forward(feat);
        feat = nonlocal[i]->forward(feat, compatibility, image_context, extras);
    }
    return feat;
}

torch::Tensor NonLocalNetImpl::forward(const torch::Tensor& corr,
                                       const torch::Tensor& compatibility,
                                       const torch::Tensor& image_context,
                                       const FusionQueryExtras& extras,
                                       const torch::Tensor& texture_features) {
    return run_blocks(corr, compatibility, image_context, extras, texture_features);
}

torch::Tensor NonLocalNetImpl::forward(const torch::Tensor& corr,
                                       const CompatibilityGraph& compatibility,
                                       const torch::Tensor& image_context,
                                       const FusionQueryExtras& extras,
                                       const torch::Tensor& texture_features) {
    return run_blocks(corr, compatibility, image_context, extras, texture_features);
}

torch::Tensor NonLocalNetImpl::forward(const torch::Tensor& corr,
                                       const SparseCompatibility& compatibility,
                                       const torch::Tensor& image_context,
                                       const FusionQueryExtras& extras,
                                       const torch::Tensor& texture_features) {
    return run_blocks(corr, compatibility, image_context, extras, texture_features);
}

PointDSCOptions PointDSCOptions::from_config(const BackboneConfig& config) {
    config.validate();
    PointDSCOptions o;
    o.in_dim(config.in_dim).num_layers(config.num_layers).num_channels(config.num_channels);
    o.sigma_d(config.sigma_d);
    o.solver().inlier_threshold = config.inlier_threshold;
    o.solver().nms_radius = config.inlier_threshold;
    o.solver().refine_threshold = config.inlier_threshold;
    o.gmf().enabled(config.gmf).fusion1(config.gmf_fusion1).lcpe(config.gmf_lcpe);
    o.gmf().morton_lcpe(config.gmf_lcpe_order == LCPEOrder::kMorton).pixel_pe(config.gmf_pixel_pe);
    o.texture(config.texture_concat);
    o.graph_features(config.graph_features);
    return o;
}

BackboneOutput PointDSCInference::output() const {
    BackboneOutput out;
    out.features = features;
    out.logits = logits;
    std::vector<torch::Tensor> T;
    std::vector<torch::Tensor> labels;
    for (const SeedSolution& s : sets) {
        T.push_back(s.final_trans);
        labels.push_back(s.initial_labels);
        out.status.push_back({s.valid, s.reason});
    }
    out.T_tgt_src = torch::stack(T);
    out.inlier_mask = torch::stack(labels);
    return out;
}

PointDSCImpl::PointDSCImpl(const PointDSCOptions& options_) : options(options_) { reset(); }

void PointDSCImpl::reset() {
    require(options.sigma_d() > 0, "PointDSCOptions.sigma_d = ", options.sigma_d(),
            ": must be > 0 (m)");
    require(options.sigma() > 0, "PointDSCOptions.sigma = ", options.sigma(), ": must be > 0");
    options.solver().validate();
    options.tiling().validate();
    options.graph_feature_options().validate();
    const int64_t c = options.num_channels();
    // Registration order = the reference's state_dict order (sigma, sigma_spat, encoder, head).
    sigma = register_parameter("sigma", torch::full({1}, options.sigma(), torch::kFloat32));
    sigma_spat =
        register_parameter("sigma_spat", torch::full({1}, options.sigma_d(), torch::kFloat32),
                           /*requires_grad=*/false);
    encoder = register_module(
        "encoder",
        NonLocalNet(NonLocalNetOptions(texture_input_dim(options.in_dim(), options.texture()) +
                                           (options.graph_features() ? kGraphFeatureChannels : 0),
                                       options.num_layers(), c)
                        .gmf(options.gmf())
                        .texture(options.texture())));
    const int64_t head_in = c + (options.graph_features() ? kGraphFeatureChannels : 0);
    classification = register_module(
        "classification", nn::Sequential(nn::Conv1d(nn::Conv1dOptions(head_in, 32, 1)), nn::ReLU(),
                                         nn::Conv1d(nn::Conv1dOptions(32, 32, 1)), nn::ReLU(),
                                         nn::Conv1d(nn::Conv1dOptions(32, 1, 1))));
    reset_parameters();
}

void PointDSCImpl::reset_parameters() {
    torch::NoGradGuard no_grad;
    for (const auto& m : modules(/*include_self=*/false)) {
        if (auto* conv = m->as<nn::Conv1d>()) {
            nn::init::xavier_normal_(conv->weight, 1.0);
        } else if (auto* linear = m->as<nn::Linear>()) {  // GMF's fusion layers
            nn::init::xavier_normal_(linear->weight, 1.0);
        } else if (auto* bn = m->as<nn::BatchNorm1d>()) {
            nn::init::ones_(bn->weight);
            nn::init::zeros_(bn->bias);
        }
    }
}

torch::Tensor PointDSCImpl::compatibility(const BackboneInput& input) {
    input.validate(options.in_dim());
    torch::NoGradGuard no_grad;
    return spatial_compatibility(pairwise_distance(input.src), pairwise_distance(input.tgt),
                                 sigma_spat);
}

CompatibilityGraph PointDSCImpl::compatibility_graph(const BackboneInput& input) {
    input.validate(options.in_dim());
    torch::NoGradGuard no_grad;
    return CompatibilityGraph::build(input.src, input.tgt, sigma_spat, options.tiling());
}

bool PointDSCImpl::uses_tiled(const BackboneInput& input) const {
    switch (options.evaluation()) {
        case PointDSCEvaluation::kDense:
            return false;
        case PointDSCEvaluation::kTiled:
            return true;
        case PointDSCEvaluation::kAuto:
            break;
    }
    return input.src.device().is_cpu() && !torch::GradMode::is_enabled();
}

bool PointDSCImpl::uses_sparse_training(const BackboneInput& input) const {
    // Elsewhere (other devices, other dtypes) the dense form, which autograd covers everywhere.
    return options.sparse_training() && options.evaluation() == PointDSCEvaluation::kAuto &&
           torch::GradMode::is_enabled() && input.src.device().is_cpu() &&
           input.corr.scalar_type() == torch::kFloat32;
}

PointDSCInference PointDSCImpl::run_network(const BackboneInput& input, torch::Tensor* src_dist) {
    input.validate(options.in_dim(), sigma.device(), "PointDSC");
    PointDSCInference out;
    validate_texture_input(input, options.texture(), "PointDSC (texture " +
                                                         name_of(options.texture()) + ")");
    const torch::Tensor plain_corr = texture_corr(input, options.texture()).permute({0, 2, 1});
    // The graph channels [B, 2, N] join the input once β exists (each branch below builds its own
    // form of β), and the head's input after the blocks.
    const auto with_graph = [&](const auto& beta) {
        if (!options.graph_features()) return plain_corr;
        out.graph_features = graph_features(beta, options.graph_feature_options())
                                 .to(plain_corr.device())
                                 .permute({0, 2, 1});
        return torch::cat({plain_corr, out.graph_features}, 1);
    };
    const torch::Tensor texture_features =
        encoder->texture ? encoder->texture->sample(input) : torch::Tensor();
    FusionQueryExtras extras;
    if (options.gmf().enabled()) {
        validate_gmf_images(input, "PointDSC (GMF)");
        out.image_context = encoder->image_context(input);
        extras = fusion2_extras(options.gmf(), input, "PointDSC (GMF)");
    }
    if (uses_tiled(input)) {
        if (!input.src.device().is_cpu()) {
            throw InvalidArgument("PointDSC: PointDSCEvaluation::kTiled is CPU-only, input on " +
                                  input.src.device().str());
        }
        *src_dist = torch::Tensor();
        out.graph = std::make_shared<const CompatibilityGraph>(
            CompatibilityGraph::build(input.src, input.tgt, sigma_spat, options.tiling()));
        const torch::Tensor corr =
            options.graph_features()
                ? with_graph(SparseCompatibility::from_points(input.src, input.tgt, sigma_spat))
                : plain_corr;
        out.features = encoder->forward(corr, *out.graph, out.image_context, extras, texture_features);
    } else if (uses_sparse_training(input)) {
        // Training on the CPU: the same attention, exactly, through the β > 0 entries only, and β
        // built row by row from the points (no N×N tensor; the solver computes its distances row
        // by row as in the tiled form).
        *src_dist = torch::Tensor();
        out.sparse = SparseCompatibility::from_points(input.src, input.tgt, sigma_spat);
        out.features = encoder->forward(with_graph(out.sparse), out.sparse, out.image_context,
                                        extras, texture_features);
    } else {
        {
            torch::NoGradGuard no_grad;
            *src_dist = pairwise_distance(input.src);
            out.compatibility =
                spatial_compatibility(*src_dist, pairwise_distance(input.tgt), sigma_spat);
        }
        out.features = encoder->forward(with_graph(out.compatibility), out.compatibility,
                                        out.image_context, extras, texture_features);
    }
    out.logits = classification
                     ->forward(options.graph_features()
                                   ? torch::cat({out.features, out.graph_features}, 1)
                                   : out.features)
                     .squeeze(1);
    out.normed_features = nn::functional::normalize(
        out.features.permute({0, 2, 1}), nn::functional::NormalizeFuncOptions().p(2).dim(-1));
    return out;
}

BackboneOutput PointDSCImpl::forward(const BackboneInput& input) {
    torch::Tensor src_dist;
    PointDSCInference net = run_network(input, &src_dist);
    BackboneOutput out;
    out.features = net.features;
    out.logits = net.logits;
    // The reference builds M only when not testing; it feeds the spectral-matching loss.
    if (is_training()) out.similarity = feature_similarity(net.normed_features, sigma);
    return out;
}

PointDSCInference PointDSCImpl::infer_detailed(const BackboneInput& input) {
    torch::Tensor src_dist;
    PointDSCInference out = run_network(input, &src_dist);
    torch::NoGradGuard no_grad;
    for (int64_t b = 0; b < input.batch_size(); ++b) {
        // Without the dense distances (tiled) the solver's NMS computes them row by row.
        out.sets.push_back(solve_seeds(out.logits[b], out.normed_features[b], input.src[b],
                                       input.tgt[b], src_dist.defined() ? src_dist[b] : src_dist,
                                       sigma, sigma_spat, options.solver()));
    }
    return out;
}

BackboneOutput PointDSCImpl::infer(const BackboneInput& input) {
    return infer_detailed(input).output();
}

}  // namespace gmf::models
