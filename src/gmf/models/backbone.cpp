// SPDX-License-Identifier: MIT
#include "gmf/models/backbone.hpp"

#include <map>
#include <mutex>
#include <sstream>

#include "gmf/core/error.hpp"
#include "gmf/models/backbones/pointdsc.hpp"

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

// Built-ins; later backbones (pointcn, 3dregnet, dgr) add a line here.
std::map<std::string, BackboneFactory>& registry() {
    static std::map<std::string, BackboneFactory> r = {
        {"pointdsc",
         [](const BackboneConfig& c) -> std::shared_ptr<Backbone> {
             return std::make_shared<PointDSCImpl>(PointDSCOptions::from_config(c));
         }},
    };
    return r;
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
}

void BackboneConfig::validate() const {
    const auto fail = [](const std::string& field, const std::string& value,
                         const std::string& why) {
        throw InvalidArgument("BackboneConfig." + field + " = " + value + ": " + why);
    };
    if (in_dim <= 0) fail("in_dim", std::to_string(in_dim), "must be positive");
    if (num_layers <= 0) fail("num_layers", std::to_string(num_layers), "must be positive");
    if (num_channels <= 0 || num_channels % 2 != 0) {
        fail("num_channels", std::to_string(num_channels), "must be positive and even");
    }
    if (!(sigma_d > 0)) fail("sigma_d", std::to_string(sigma_d), "must be > 0 (metres)");
    if (!(inlier_threshold > 0)) {
        fail("inlier_threshold", std::to_string(inlier_threshold), "must be > 0 (metres)");
    }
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
    return factory(config);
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
