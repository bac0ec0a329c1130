// SPDX-License-Identifier: MIT
#include "gmf/models/backbone_config.hpp"

#include "gmf/core/error.hpp"

namespace gmf::models {

namespace {

template <class Enum>
std::optional<Enum> variant_named(const VariantNames<Enum>& table, const std::string& name) {
    for (const auto& [n, value] : table) {
        if (n == name) return value;
    }
    return std::nullopt;
}

// The tables list every enumerator, so a name is always found.
template <class Enum>
std::string name_in(const VariantNames<Enum>& table, Enum value) {
    for (const auto& [n, v] : table) {
        if (v == value) return n;
    }
    return table.front().first;
}

}  // namespace

const VariantNames<RegNet3DSolver>& regnet3d_solver_names() {
    static const VariantNames<RegNet3DSolver> names = {{"regression", RegNet3DSolver::kRegression},
                                                       {"svd", RegNet3DSolver::kWeightedSVD}};
    return names;
}

const VariantNames<TextureConcat>& texture_concat_names() {
    static const VariantNames<TextureConcat> names = {{"none", TextureConcat::kNone},
                                                      {"rgb", TextureConcat::kRgb},
                                                      {"features", TextureConcat::kFeatures}};
    return names;
}

const VariantNames<LCPEOrder>& lcpe_order_names() {
    static const VariantNames<LCPEOrder> names = {{"index", LCPEOrder::kIndex},
                                                  {"morton", LCPEOrder::kMorton}};
    return names;
}

std::optional<RegNet3DSolver> regnet3d_solver_from_name(const std::string& name) {
    return variant_named(regnet3d_solver_names(), name);
}
std::optional<TextureConcat> texture_concat_from_name(const std::string& name) {
    return variant_named(texture_concat_names(), name);
}
std::optional<LCPEOrder> lcpe_order_from_name(const std::string& name) {
    return variant_named(lcpe_order_names(), name);
}
std::string name_of(RegNet3DSolver solver) { return name_in(regnet3d_solver_names(), solver); }
std::string name_of(TextureConcat mode) { return name_in(texture_concat_names(), mode); }
std::string name_of(LCPEOrder order) { return name_in(lcpe_order_names(), order); }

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
