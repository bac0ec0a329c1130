// SPDX-License-Identifier: MIT
// Paper Table 7: what each part of GMF buys. GMF with one component removed at a time, against
// the full GMF and the plain backbone (= without Fusion-2, where every image path ends).
#include "gmf/experiments/model_variants.hpp"
#include "gmf/experiments/rows.hpp"
#include "gmf/experiments/studies.hpp"
#include "gmf/training/trainer.hpp"

namespace gmf::experiments {

ExperimentReport ablation_study(const ExperimentOptions& o) {
    const std::string& m = o.study_backbone;
    ExperimentReport r = study_report(
        o, "ablation",
        "GMF on " + m + " with one component removed, and the two concatenation baselines (paper "
        "Table 7); the deltas are each variant minus the plain backbone.");
    const auto sets = experiment_sets(o);
    const std::vector<std::pair<std::string, ModelVariant>> variants = {
        {"none (plain " + m + ")", plain_variant(m)},
        {"w/o Fusion-1", {m + "+gmf-no-fusion1", {}, m, [](training::TrainOptions& t) {
                              t.backbone.gmf = true;
                              t.backbone.gmf_fusion1 = false;
                          }}},
        {"w/o LCPE", {m + "+gmf-no-lcpe", {}, m, [](training::TrainOptions& t) {
                          t.backbone.gmf = true;
                          t.backbone.gmf_lcpe = false;
                      }}},
        {"full GMF", gmf_variant(m)},
        // The paper's two baselines: colours sampled through each camera as 6 more inputs, and
        // ResNet features at the end points' pixels concatenated to F_p (no fusion layers).
        {"[xyz rgb] concatenation", {m + "-concat-rgb", {}, m, [](training::TrainOptions& t) {
                                         t.backbone.texture_concat = models::TextureConcat::kRgb;
                                     }}},
        {"texture-feature concatenation",
         {m + "-concat-features", {}, m, [](training::TrainOptions& t) {
              t.backbone.texture_concat = models::TextureConcat::kFeatures;
          }}},
        // Beyond the paper (issue 4 item 6), each against the same plain backbone.
        {"GMF, LCPE in Morton order", {m + "+gmf-morton", {}, m, [](training::TrainOptions& t) {
                                           t.backbone.gmf = true;
                                           t.backbone.gmf_lcpe_order = models::LCPEOrder::kMorton;
                                       }}},
        {"GMF + pixel encoding", {m + "+gmf-pixel-pe", {}, m, [](training::TrainOptions& t) {
                                      t.backbone.gmf = true;
                                      t.backbone.gmf_pixel_pe = true;
                                  }}},
    };
    std::vector<ModelVariant> vs;
    for (const auto& v : variants) vs.push_back(v.second);
    const auto paths = require_variants(o, vs);
    for (const auto& set : sets) {
        std::vector<ExperimentRow> set_rows;
        for (std::size_t k = 0; k < variants.size(); ++k) {
            set_rows.push_back({m + " " + variants[k].first + " / " + set.benchmark, m,
                                variants[k].first, set.benchmark,
                                evaluate_row(o, set, m, paths[k])});
        }
        // Each variant against the plain backbone: what the part that is left buys.
        for (std::size_t k = 1; k < set_rows.size(); ++k) {
            r.comparisons.push_back({m + " " + variants[k].first + " / " + set.benchmark,
                                     set_rows[k].result.summary, set_rows[0].result.summary});
        }
        for (auto& row : set_rows) r.rows.push_back(std::move(row));
    }
    return r;
}

}  // namespace gmf::experiments
