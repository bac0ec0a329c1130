// SPDX-License-Identifier: MIT
// Paper Table 4: which losses GMF trains best with; the study backbone with each set, W and Wo.
#include "gmf/experiments/model_variants.hpp"
#include "gmf/experiments/rows.hpp"
#include "gmf/experiments/studies.hpp"
#include "gmf/training/trainer.hpp"

namespace gmf::experiments {

ExperimentReport losses_study(const ExperimentOptions& o) {
    const std::string& m = o.study_backbone;
    ExperimentReport r = study_report(
        o, "losses",
        m + " trained with BCE, BCE + spectral matching (its default) and BCE + transformation "
            "loss, each without (Wo) and with (W) GMF (paper Table 4).");
    const auto sets = experiment_sets(o);
    struct Loss {
        std::string name, label;
        double sm, t;
    };
    const std::vector<Loss> losses = {{"bce", "BCE", 0, 0}, {"bce+sm", "BCE+SM", 1, 0},
                                      {"bce+t", "BCE+T", 0, 1}};
    r.rows = ransac_rows(o, sets);
    for (const auto& l : losses) {
        const auto defaults = training::LossWeights::for_model(m);
        // The backbone's own losses (PointDSC: BCE + SM) are the plain <m> and <m>+gmf models.
        const bool is_default = defaults.spectral_matching == l.sm && defaults.transformation == l.t;
        const auto set_losses = [l](training::TrainOptions& t) {
            t.losses.spectral_matching = l.sm;
            t.losses.transformation = l.t;
        };
        ModelVariant wo{m + "-" + l.name, {}, m, set_losses};
        ModelVariant w{m + "+gmf-" + l.name, {}, m, [set_losses](training::TrainOptions& t) {
                           set_losses(t);
                           t.backbone.gmf = true;
                       }};
        if (is_default) {
            wo.aliases = {m};
            w.aliases = {m + "+gmf"};
        }
        const auto paths = require_variants(o, {wo, w});
        for (const auto& set : sets) {
            ExperimentRow r_wo{m + " [" + l.label + "] / " + set.benchmark, m, "Wo " + l.label,
                               set.benchmark, evaluate_row(o, set, m, paths[0])};
            ExperimentRow r_w{m + "+gmf [" + l.label + "] / " + set.benchmark, m, "W " + l.label,
                              set.benchmark, evaluate_row(o, set, m, paths[1])};
            r.comparisons.push_back({m + " [" + l.label + "] / " + set.benchmark,
                                     r_w.result.summary, r_wo.result.summary});
            r.rows.push_back(std::move(r_wo));
            r.rows.push_back(std::move(r_w));
        }
    }
    return r;
}

}  // namespace gmf::experiments
