// SPDX-License-Identifier: MIT
// Paper Tables 5 and 6: how much a GMF model suffers when one view (the target's) is under bad
// lighting or noise.
#include "gmf/core/error.hpp"
#include "gmf/experiments/model_variants.hpp"
#include "gmf/experiments/rows.hpp"
#include "gmf/experiments/studies.hpp"

namespace gmf::experiments {

ExperimentReport robustness_study(const ExperimentOptions& o, const std::string& name,
                                  const std::vector<std::string>& perturbations,
                                  const std::string& intro) {
    ExperimentReport r = study_report(o, name, intro);
    const auto sets = experiment_sets(o);
    std::vector<data::ImagePerturbation> parsed;
    for (const auto& spec : perturbations) parsed.push_back(data::ImagePerturbation::parse(spec));
    std::size_t found = 0;
    for (const auto& m : o.backbones) {
        const auto w = resolve_variant(o, gmf_variant(m));
        if (w.empty()) continue;
        ++found;
        for (const auto& set : sets) {
            r.rows.push_back({m + "+gmf [none] / " + set.benchmark, m, "none", set.benchmark,
                              evaluate_row(o, set, m, w)});
            for (const auto& p : parsed) {
                r.rows.push_back({m + "+gmf [" + p.to_string() + "] / " + set.benchmark, m,
                                  p.to_string(), set.benchmark, evaluate_row(o, set, m, w, p)});
            }
        }
    }
    if (found == 0) {
        throw IoError(o.models.string() +
                      ": no <model>+gmf.pt (or <model>+gmf/best.pt) model; give --train to train one");
    }
    return r;
}

ExperimentReport lighting_study(const ExperimentOptions& o) {
    // Paper Table 5: factors drawn from four intervals, one view of each pair.
    std::vector<std::string> specs;
    for (const char* kind : {"even", "uneven"}) {
        for (const char* range : {"0.3-1.8", "0.5-1.5", "0.75-1.25", "0.9-1.1"}) {
            specs.push_back(std::string(kind) + ":" + range);
        }
    }
    return robustness_study(o, "lighting", specs,
                            "GMF models with the target view's brightness scaled by an even or "
                            "uneven (gradient) map, factors from each interval (paper Table 5).");
}

ExperimentReport noise_study(const ExperimentOptions& o) {
    return robustness_study(o, "noise", {"random", "salt", "gaussian"},
                            "GMF models with random, salt or Gaussian noise on the target view "
                            "(paper Table 6).");
}

}  // namespace gmf::experiments
