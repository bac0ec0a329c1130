// SPDX-License-Identifier: MIT
#include "gmf/experiments/rows.hpp"
#include "gmf/experiments/model_variants.hpp"
#include "gmf/pipeline/learned_estimator.hpp"

namespace gmf::experiments {

pipeline::EvaluateResult evaluate_row(const ExperimentOptions& o, const ExperimentSet& set,
                                      const std::string& method,
                                      const std::filesystem::path& weights,
                                      const data::ImagePerturbation& perturbation,
                                      bool dgr_safeguard) {
    pipeline::EvaluateOptions eo;
    eo.registration = set.registration;
    eo.registration.method = method;
    eo.registration.ransac.max_iterations = o.ransac_iterations;
    eo.registration.max_correspondences = o.max_correspondences;
    eo.keypoints = o.keypoints;
    eo.detailed_pairs = 1;  // the report draws each row's first pair
    if (!weights.empty()) {
        // GMF as each checkpoint was trained.
        pipeline::LearnedEstimatorOptions lo = pipeline::learned_estimator_options(
            method, weights, eo.registration.ransac, eo.registration.seed, std::nullopt);
        lo.backbone.inference.dgr_safeguard = dgr_safeguard;
        if (method == "3dregnet") lo.backbone.inference.regnet3d_solver = o.regnet_solver;
        lo.safeguard = false;  // the paper's pure rows
        lo.threads = o.threads;
        eo.registration.estimator = pipeline::make_learned_estimator(lo);
    }
    eo.protocol = experiment_protocol(set.benchmark);
    eo.progress = o.progress;
    eo.view_perturbation = perturbation;
    eo.render_missing_views = o.render_missing_views;
    data::FragmentDatasetOptions fo;
    fo.benchmark = set.benchmark;
    fo.max_pairs = o.max_pairs;
    fo.with_images_only = !o.render_missing_views;
    const data::FragmentDataset ds(set.root, fo);
    return pipeline::evaluate_dataset(ds, eo);
}

std::vector<ExperimentRow> ransac_rows(const ExperimentOptions& o,
                                       const std::vector<ExperimentSet>& sets) {
    std::vector<ExperimentRow> rows;
    for (const auto& set : sets) {
        rows.push_back({"ransac-" + std::to_string(o.ransac_iterations / 1000) + "k / " + set.benchmark,
                        "ransac", "", set.benchmark, evaluate_row(o, set, "ransac")});
    }
    return rows;
}

void add_w_wo_rows(const ExperimentOptions& o, const std::vector<ExperimentSet>& sets,
                   const std::string& m, const std::filesystem::path& wo,
                   const std::filesystem::path& w, std::vector<ExperimentRow>* rows,
                   std::vector<evaluation::MethodComparison>* comparisons) {
    std::vector<std::pair<std::string, bool>> forms = {{m, true}};
    if (m == "dgr") forms = {{"dgr", false}, {"dgr (s.g)", true}};
    for (const auto& set : sets) {
        for (const auto& [label, safeguard] : forms) {
            ExperimentRow r_wo{label + " / " + set.benchmark, m, "Wo", set.benchmark,
                               evaluate_row(o, set, m, wo, {}, safeguard)};
            ExperimentRow r_w{label + "+gmf / " + set.benchmark, m, "W", set.benchmark,
                              evaluate_row(o, set, m, w, {}, safeguard)};
            comparisons->push_back({label + " / " + set.benchmark, r_w.result.summary,
                                    r_wo.result.summary});
            rows->push_back(std::move(r_wo));
            rows->push_back(std::move(r_w));
        }
    }
}

}  // namespace gmf::experiments
