// SPDX-License-Identifier: MIT
#include "gmf/models/backbone.hpp"

#include <algorithm>

#include <cmath>
#include <map>
#include <mutex>
#include <sstream>

#include "gmf/core/error.hpp"
#include "gmf/models/backbones/dgr.hpp"
#include "gmf/models/backbones/pointcn.hpp"
#include "gmf/models/backbones/pointdsc.hpp"
#include "gmf/models/backbones/regnet3d.hpp"
#include "gmf/models/nn/geometry.hpp"

namespace gmf::models {

namespace {

std::string input_shape(const torch::Tensor& t) {
    std::ostringstream s;
    s << t.sizes();
    return s.str();
}

void require_input(bool ok, const std::string& field, const std::string& what) {
    if (!ok) throw InvalidArgument("BackboneInput." + field + ": " + what);
}

void check_points(const torch::Tensor& t, const std::string& field, int64_t b, int64_t n,
                  int64_t width, const torch::Tensor& ref) {
    require_input(t.defined(), field, "undefined");
    require_input(
        t.dim() == 3 && t.size(0) == b && t.size(1) == n && (width < 0 || t.size(2) == width),
        field,
        "shape " + input_shape(t) + ", expected [" + std::to_string(b) + ", " + std::to_string(n) +
            ", " + (width < 0 ? std::string("D") : std::to_string(width)) + "]");
    require_input(t.scalar_type() == torch::kFloat32, field,
                  std::string("dtype ") + c10::toString(t.scalar_type()) + ", expected float32");
    require_input(t.device() == ref.device(), field,
                  "on " + t.device().str() + ", src on " + ref.device().str());
    require_input(torch::isfinite(t).all().item<bool>(), field, "contains NaN or Inf");
}

std::map<std::string, BackboneFactory>& registry() {
    static std::map<std::string, BackboneFactory> r = {
        {"dgr",
         [](const BackboneConfig& c) -> std::shared_ptr<Backbone> {
             return std::make_shared<DGRImpl>(DGROptions::from_config(c));
         }},
        {"pointdsc",
         [](const BackboneConfig& c) -> std::shared_ptr<Backbone> {
             return std::make_shared<PointDSCImpl>(PointDSCOptions::from_config(c));
         }},
        {"pointcn",
         [](const BackboneConfig& c) -> std::shared_ptr<Backbone> {
             return std::make_shared<PointCNImpl>(PointCNOptions::from_config(c));
         }},
        {"3dregnet",
         [](const BackboneConfig& c) -> std::shared_ptr<Backbone> {
             return std::make_shared<RegNet3DImpl>(RegNet3DOptions::from_config(c));
         }},
    };
    return r;
}

// weighted_procrustes (nn/geometry.hpp) without its N×N diag(w): the same centroids (Σw + 1e-6),
// H = Σ w_i a_i b_iᵀ and reflection fix, in O(N) memory, for sets of all correspondences (N up
// to 50 000 at test time) rather than PointDSC's 40-point neighbourhoods.
torch::Tensor backbone_weighted_kabsch(const torch::Tensor& a, const torch::Tensor& b,
                                       const torch::Tensor& w) {
    const torch::Tensor weights = torch::clamp_min(w, 0.0).unsqueeze(2);  // [S, n, 1]
    const torch::Tensor denom = weights.sum(1, /*keepdim=*/true) + 1e-6;
    const torch::Tensor ca = (a * weights).sum(1, /*keepdim=*/true) / denom;  // [S, 1, 3]
    const torch::Tensor cb = (b * weights).sum(1, /*keepdim=*/true) / denom;
    const torch::Tensor H = ((a - ca) * weights).transpose(1, 2).matmul(b - cb);  // [S, 3, 3]
    auto [U, S, V] = torch::svd(H);
    const torch::Tensor Ut = U.transpose(1, 2);
    const torch::Tensor det = torch::det(V.matmul(Ut));
    // diag(1, 1, det) as a product, not an in-place copy, so autograd sees it.
    const torch::Tensor ones = torch::ones_like(det);
    const torch::Tensor D = torch::diag_embed(torch::stack({ones, ones, det}, 1));
    const torch::Tensor R = V.matmul(D).matmul(Ut);
    const torch::Tensor t = cb.transpose(1, 2) - R.matmul(ca.transpose(1, 2));  // [S, 3, 1]
    const torch::Tensor bottom = torch::zeros({a.size(0), 1, 4}, a.options());
    bottom.select(2, 3).fill_(1.0);
    return torch::cat({torch::cat({R, t}, 2), bottom}, 1);
}

// Residuals ‖T p − q‖ in float64 -> [B, N] bool under τ; false everywhere for invalid sets.
torch::Tensor residual_mask(const BackboneInput& input, const torch::Tensor& T64, double tau,
                            const std::vector<SolverStatus>& status) {
    const torch::Tensor warped = transform_points(T64, input.src.to(torch::kFloat64));
    torch::Tensor mask = (warped - input.tgt.to(torch::kFloat64)).norm(2, -1) < tau;
    for (size_t b = 0; b < status.size(); ++b) {
        if (!status[b].valid) mask[static_cast<int64_t>(b)].fill_(false);
    }
    return mask;
}

std::mutex& registry_mutex() {
    static std::mutex m;
    return m;
}

}  // namespace

BackboneInput BackboneInput::from_points(const torch::Tensor& src, const torch::Tensor& tgt) {
    BackboneInput in;
    in.src = src.to(torch::kFloat32);
    in.tgt = tgt.to(torch::kFloat32);
    require_input(in.src.dim() == 3 && in.src.size(2) == 3, "src",
                  "shape " + input_shape(in.src) + ", expected [B, N, 3]");
    require_input(in.tgt.sizes() == in.src.sizes(), "tgt",
                  "shape " + input_shape(in.tgt) + ", src is " + input_shape(in.src));
    const torch::Tensor both = torch::cat({in.src, in.tgt}, -1);
    // The mean in float64, rounded once: a float32 sum over N drifts (numpy's, which made the
    // reference fixture's input, is off by ~2e-6 at N = 1000), and centring should not depend
    // on the reduction order.
    const torch::Tensor mean = both.to(torch::kFloat64).mean(1, /*keepdim=*/true);
    in.corr = both - mean.to(torch::kFloat32);
    return in;
}

BackboneInput BackboneInput::from_correspondences(const Correspondences& c, torch::Device device) {
    validate_correspondences(c, "BackboneInput::from_correspondences");
    const auto n = static_cast<int64_t>(c.size());
    torch::Tensor src = torch::empty({1, n, 3}, torch::kFloat32);
    torch::Tensor tgt = torch::empty({1, n, 3}, torch::kFloat32);
    auto s = src.accessor<float, 3>();
    auto t = tgt.accessor<float, 3>();
    for (int64_t i = 0; i < n; ++i) {
        for (int64_t d = 0; d < 3; ++d) {
            s[0][i][d] = static_cast<float>(c.src[static_cast<size_t>(i)][d]);
            t[0][i][d] = static_cast<float>(c.tgt[static_cast<size_t>(i)][d]);
        }
    }
    return from_points(src.to(device), tgt.to(device));
}

void BackboneInput::validate(int64_t corr_dim) const {
    require_input(
        src.defined() && src.dim() == 3 && src.size(2) == 3, "src",
        src.defined() ? "shape " + input_shape(src) + ", expected [B, N, 3]" : "undefined");
    const int64_t b = src.size(0);
    const int64_t n = src.size(1);
    require_input(b > 0 && n > 0, "src", "empty batch " + input_shape(src));
    check_points(src, "src", b, n, 3, src);
    check_points(tgt, "tgt", b, n, 3, src);
    check_points(corr, "corr", b, n, corr_dim, src);
    if (descriptors.defined()) check_points(descriptors, "descriptors", b, n, -1, src);
    if (src_pixels.defined()) check_points(src_pixels, "src_pixels", b, n, 2, src);
    if (tgt_pixels.defined()) check_points(tgt_pixels, "tgt_pixels", b, n, 2, src);
}

void BackboneInput::validate(int64_t corr_dim, const torch::Device& model_device,
                             const std::string& who) const {
    validate(corr_dim);
    if (src.device() != model_device) {
        throw InvalidArgument(who + ": input on " + src.device().str() + ", model on " +
                              model_device.str() + " (move one with .to())");
    }
}

void WeightedSVDOptions::validate() const {
    if (!std::isfinite(inlier_threshold) || !(inlier_threshold > 0)) {
        throw InvalidArgument("WeightedSVDOptions.inlier_threshold = " +
                              std::to_string(inlier_threshold) + ": must be finite and > 0 (m)");
    }
    if (min_support < 3) {
        throw InvalidArgument("WeightedSVDOptions.min_support = " + std::to_string(min_support) +
                              ": must be >= 3 (a rigid transform needs 3 points)");
    }
}

torch::Tensor inlier_weights(const torch::Tensor& logits) {
    return torch::relu(torch::tanh(logits));
}

torch::Tensor Backbone::training_transform(const BackboneInput& input, const BackboneOutput& out) {
    return weighted_svd_transform(input, out.logits);
}

torch::Tensor weighted_svd_transform(const BackboneInput& input, const torch::Tensor& logits) {
    return backbone_weighted_kabsch(input.src, input.tgt, inlier_weights(logits));
}

void solve_weighted_svd(const BackboneInput& input, const WeightedSVDOptions& options,
                        BackboneOutput* out) {
    options.validate();
    torch::NoGradGuard no_grad;
    const torch::Tensor w = inlier_weights(out->logits.detach()).to(torch::kFloat64);
    // float64 as DGR's solver: float32 Procrustes on metre-scale scenes loses ~1e-5 m.
    torch::Tensor T = backbone_weighted_kabsch(input.src.to(torch::kFloat64),
                                               input.tgt.to(torch::kFloat64), w);
    const torch::Tensor support = (w > 0).sum(1).cpu();
    const torch::Tensor finite = torch::isfinite(T).flatten(1).all(1).cpu();
    out->status.clear();
    for (int64_t b = 0; b < T.size(0); ++b) {
        SolverStatus s;
        const int64_t n = support[b].item<int64_t>();
        if (n < options.min_support) {
            s = {false, "only " + std::to_string(n) +
                            " correspondences have a positive inlier weight (logit > 0); need " +
                            std::to_string(options.min_support)};
        } else if (!finite[b].item<bool>()) {
            s = {false, "weighted Procrustes gave a non-finite transform"};
        }
        if (!s.valid) T[b].copy_(torch::eye(4, T.options()));
        out->status.push_back(s);
    }
    out->inlier_mask = residual_mask(input, T, options.inlier_threshold, out->status);
    out->T_tgt_src = T.to(torch::kFloat32);
}

void label_by_residual(const BackboneInput& input, double inlier_threshold, BackboneOutput* out) {
    torch::NoGradGuard no_grad;
    torch::Tensor T = out->T_tgt_src.detach().to(torch::kFloat64).clone();
    const torch::Tensor finite = torch::isfinite(T).flatten(1).all(1).cpu();
    out->status.clear();
    for (int64_t b = 0; b < T.size(0); ++b) {
        SolverStatus s;
        if (!finite[b].item<bool>()) {
            s = {false, "the regressed transform is not finite"};
            T[b].copy_(torch::eye(4, T.options()));
        }
        out->status.push_back(s);
    }
    out->inlier_mask = residual_mask(input, T, inlier_threshold, out->status);
    out->T_tgt_src = T.to(torch::kFloat32);
}

std::shared_ptr<Backbone> make_backbone(const std::string& name, const BackboneConfig& config) {
    config.validate();
    BackboneFactory factory;
    {
        std::lock_guard<std::mutex> lock(registry_mutex());
        const auto it = registry().find(name);
        if (it == registry().end()) {
            std::string known;
            for (const auto& item : registry()) known += (known.empty() ? "" : ", ") + item.first;
            throw InvalidArgument("unknown backbone '" + name + "' (known: " + known + ")");
        }
        factory = it->second;
    }
    // Every built-in backbone has the GMF integration (spec §4); a registered extension that
    // ignores config.gmf would silently train its plain form, so GMF needs a known name.
    static const char* const with_gmf[] = {"pointdsc", "pointcn", "3dregnet", "dgr"};
    if (config.gmf && std::find(std::begin(with_gmf), std::end(with_gmf), name) ==
                          std::end(with_gmf)) {
        throw InvalidArgument("backbone '" + name + "': has no GMF integration (available: " +
                              "pointdsc, pointcn, 3dregnet, dgr); use it without GMF");
    }
    // The texture baselines and the beyond-the-paper variants are built into these two only; any
    // other backbone would silently ignore them.
    const bool variant = config.texture_concat != TextureConcat::kNone ||
                         config.gmf_lcpe_order != LCPEOrder::kIndex || config.gmf_pixel_pe;
    if (variant && name != "pointdsc" && name != "pointcn") {
        throw InvalidArgument("backbone '" + name + "': texture_concat, gmf_lcpe_order and " +
                              "gmf_pixel_pe are implemented for pointdsc and pointcn only");
    }
    if (config.graph_features && name != "pointdsc") {
        throw InvalidArgument("backbone '" + name + "': graph_features are implemented for "
                              "pointdsc only");
    }
    std::shared_ptr<Backbone> backbone = factory(config);
    backbone->configure_inference(config.inference);
    return backbone;
}

std::vector<std::string> backbone_names() {
    std::lock_guard<std::mutex> lock(registry_mutex());
    std::vector<std::string> names;
    for (const auto& item : registry()) names.push_back(item.first);
    return names;
}

void register_backbone(const std::string& name, BackboneFactory factory) {
    if (name.empty() || !factory) {
        throw InvalidArgument("register_backbone: need a non-empty name and a factory");
    }
    std::lock_guard<std::mutex> lock(registry_mutex());
    registry()[name] = std::move(factory);
}

}  // namespace gmf::models
