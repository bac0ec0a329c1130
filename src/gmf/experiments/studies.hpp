// SPDX-License-Identifier: MIT
// The paper's studies (docs/experiments.md), each a function from the options to the typed
// report that experiments/report.hpp writes. Implemented with LibTorch (in gmf::torch).
//   generalization  W vs Wo for every backbone (DGR with and without its safeguard), next to
//                   RANSAC (paper Table 2)
//   losses          the study backbone trained with BCE, BCE+SM, BCE+T, W vs Wo (Table 4)
//   lighting        the GMF models under even / uneven brightness maps, four intervals (Table 5)
//   noise           the GMF models under random, salt and Gaussian image noise (Table 6)
//   ablation        GMF without Fusion-1, without LCPE, without Fusion-2, the two concatenation
//                   baselines (Table 7), and the beyond-the-paper variants
// `timing` (Table 1) is experiments/timing.hpp.
#pragma once

#include <string>
#include <vector>

#include "gmf/experiments/experiment_options.hpp"
#include "gmf/experiments/report.hpp"

namespace gmf::experiments {

ExperimentReport generalization_study(const ExperimentOptions& options);
ExperimentReport losses_study(const ExperimentOptions& options);
ExperimentReport ablation_study(const ExperimentOptions& options);
// Each GMF model of options.backbones unperturbed, then with the target view under each
// perturbation (data::ImagePerturbation::parse specs).
ExperimentReport robustness_study(const ExperimentOptions& options, const std::string& name,
                                  const std::vector<std::string>& perturbations,
                                  const std::string& intro);
ExperimentReport lighting_study(const ExperimentOptions& options);
ExperimentReport noise_study(const ExperimentOptions& options);

// generalization, losses, lighting, noise, ablation, timing.
const std::vector<std::string>& study_names();

// The study `name` (not timing); InvalidArgument naming the known ones otherwise.
ExperimentReport run_study(const std::string& name, const ExperimentOptions& options);

// A report of `name` with its intro and what options change in every row (said above the table
// and recorded in the JSON), ready for its rows.
ExperimentReport study_report(const ExperimentOptions& options, const std::string& name,
                              const std::string& intro);

}  // namespace gmf::experiments
