// SPDX-License-Identifier: MIT
#include "gmf/models/backbone_config.hpp"

#include "gmf/core/error.hpp"

namespace gmf::models {

std::optional<RegNet3DSolver> regnet3d_solver_from_name(const std::string& name) {
    if (name == "regression") return RegNet3DSolver::kRegression;
    if (name == "svd") return RegNet3DSolver::kWeightedSVD;
    return std::nullopt;
}

std::optional<TextureConcat> texture_concat_from_name(const std::string& name) {
    if (name == "none") return TextureConcat::kNone;
    if (name == "rgb") return TextureConcat::kRgb;
    if (name == "features") return TextureConcat::kFeatures;
    return std::nullopt;
}

std::optional<LCPEOrder> lcpe_order_from_name(const std::string& name) {
    if (name == "index") return LCPEOrder::kIndex;
    if (name == "morton") return LCPEOrder::kMorton;
    return std::nullopt;
}

std::string name_of(RegNet3DSolver solver) {
    return solver == RegNet3DSolver::kWeightedSVD ? "svd" : "regression";
}

std::string name_of(TextureConcat mode) {
    switch (mode) {
        case TextureConcat::kRgb:
            return "rgb";
        case TextureConcat::kFeatures:
            return "features";
        case TextureConcat::kNone:
            break;
    }
    return "none";
}

std::string name_of(LCPEOrder order) { return order == LCPEOrder::kMorton ? "morton" : "index"; }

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
    // An ablation of GMF without GMF would silently train the plain backbone.
    if (!gmf && !gmf_fusion1) fail("gmf_fusion1", "false", "a GMF ablation; needs gmf on");
    if (!gmf && !gmf_lcpe) fail("gmf_lcpe", "false", "a GMF ablation; needs gmf on");
    // The baselines are the paper's alternatives to the fusion layers, not additions to them.
    if (gmf && texture_concat != TextureConcat::kNone) {
        fail("texture_concat", name_of(texture_concat),
             "a baseline without fusion layers; needs gmf off");
    }
    if (gmf_lcpe_order == LCPEOrder::kMorton && !(gmf && gmf_lcpe)) {
        fail("gmf_lcpe_order", "morton", "orders LCPE; needs gmf on and LCPE");
    }
    if (gmf_pixel_pe && !gmf) fail("gmf_pixel_pe", "true", "encodes Fusion-2's queries; needs gmf on");
}

}  // namespace gmf::models
