// SPDX-License-Identifier: MIT
// Paper Table 2: does GMF carry to each backbone? W vs Wo next to RANSAC on the same
// correspondences.
#include <cstdio>

#include "gmf/core/error.hpp"
#include "gmf/experiments/model_variants.hpp"
#include "gmf/experiments/rows.hpp"
#include "gmf/experiments/studies.hpp"

namespace gmf::experiments {

ExperimentReport generalization_study(const ExperimentOptions& o) {
    ExperimentReport r = study_report(
        o, "generalization",
        "W (with GMF) vs Wo (the plain backbone) on the pairs with two images, next to RANSAC on "
        "the same correspondences (paper Table 2). DGR is the network's weighted Procrustes "
        "alone, DGR (s.g) falls back to RANSAC when its weights are too few.");
    const auto sets = experiment_sets(o);
    r.rows = ransac_rows(o, sets);
    std::size_t found = 0;
    for (const auto& m : o.backbones) {
        const auto wo = resolve_variant(o, plain_variant(m));
        const auto w = resolve_variant(o, gmf_variant(m));
        if (wo.empty() || w.empty()) {
            // A partial set of models still gives a table; the line says what is missing.
            std::fprintf(stderr, "gmf experiment: %s: no %s in %s; skipped (--train trains it)\n",
                         m.c_str(), wo.empty() ? m.c_str() : (m + "+gmf").c_str(),
                         o.models.string().c_str());
            continue;
        }
        ++found;
        add_w_wo_rows(o, sets, m, wo, w, &r.rows, &r.comparisons);
    }
    if (found == 0) {
        throw IoError(o.models.string() +
                      ": no backbone has both <model>.pt and <model>+gmf.pt (or run folders "
                      "<model>/best.pt, <model>+gmf/best.pt); give --train to train them");
    }
    return r;
}

}  // namespace gmf::experiments
