// SPDX-License-Identifier: MIT
#include "evaluate_report.hpp"

#include <algorithm>

#include "gmf/evaluation/report.hpp"

namespace gmf::app {

std::string evaluate_label(const EvaluateRun& run) {
    const pipeline::RegisterOptions& o = *run.options;
    std::string label = o.method;
    if (o.estimator.needs_images) label += "+gmf";
    if (run.safeguard) label += " (safeguard)";
    if (run.perturbation.kind != data::PerturbationKind::none) {
        label += " [" + run.perturbed_view + " " + run.perturbation.to_string() + "]";
    }
    if (o.method == "ransac" && !o.estimator) {
        label += "-" + std::to_string(o.ransac.max_iterations / 1000) + "k";
    }
    return label + " / " + run.benchmark;
}

nlohmann::json evaluate_benchmark_json(const EvaluateRun& run) {
    nlohmann::json bj = evaluation::summary_json(run.result->summary);
    bj["label"] = evaluate_label(run);
    bj["protocol"] = run.protocol;
    bj["seconds"] = run.result->seconds;
    bj["rendered_views"] = run.result->rendered_views;
    bj["errors"] = run.result->errors;
    if (run.options->estimator) {
        nlohmann::json sj;
        sj["safeguard"] = run.safeguard;
        if (run.safeguard) {
            for (const char* k : {"learned", "ransac", "sc2pcr", "none"}) {
                sj[k] = std::count(run.selected.begin(), run.selected.end(), k);
            }
        }
        bj["selection"] = sj;
    }
    return bj;
}

}  // namespace gmf::app
