// SPDX-License-Identifier: MIT
// What `gmf evaluate` writes about one benchmark's run: the row label of its table and its entry
// in --json's "benchmarks". Output only; cmd_evaluate.cpp runs the evaluation.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "gmf/data/image_perturbation.hpp"
#include "gmf/pipeline/evaluate_dataset.hpp"

namespace gmf::app {

struct EvaluateRun {
    const pipeline::RegisterOptions* options = nullptr;  // the method as the flags gave it
    bool safeguard = false;          // a learned method's final selection ran
    data::ImagePerturbation perturbation;
    std::string perturbed_view;      // "src" or "tgt"
    std::string benchmark;
    std::string protocol;            // the thresholds' name
    const pipeline::EvaluateResult* result = nullptr;
    std::vector<std::string> selected;  // the selection's winner of each call (safeguard only)
};

// "pointdsc+gmf (safeguard) [tgt even:0.3-1.8] / 3DMatch", "ransac-50k / 3DLoMatch".
std::string evaluate_label(const EvaluateRun& run);
// The summary, the label, protocol, seconds, rendered views, errors and, for a learned method,
// how often each candidate of the selection won.
nlohmann::json evaluate_benchmark_json(const EvaluateRun& run);

}  // namespace gmf::app
