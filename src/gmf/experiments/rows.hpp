// SPDX-License-Identifier: MIT
// The rows of a study's table: one method (with its weights, under one image perturbation) on one
// benchmark, evaluated on the pairs whose two fragments have images, so that W and Wo see the same
// pairs. Each row keeps its first pair's detail for the report's drawing. Implemented with
// LibTorch (rows_torch.cpp, in gmf::torch).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "gmf/data/image_perturbation.hpp"
#include "gmf/evaluation/curves.hpp"
#include "gmf/experiments/experiment_sets.hpp"
#include "gmf/experiments/report.hpp"

namespace gmf::experiments {

// `method` on `set`: a classical one when `weights` is empty, else the learned backbone with those
// weights in its pure form (the paper's rows; DGR with its own RANSAC safeguard when
// dgr_safeguard), with `perturbation` on each pair's target view.
pipeline::EvaluateResult evaluate_row(const ExperimentOptions& options, const ExperimentSet& set,
                                      const std::string& method,
                                      const std::filesystem::path& weights = {},
                                      const data::ImagePerturbation& perturbation = {},
                                      bool dgr_safeguard = true);

// "ransac-50k / 3DMatch" on every set: the classical baseline of a table.
std::vector<ExperimentRow> ransac_rows(const ExperimentOptions& options,
                                       const std::vector<ExperimentSet>& sets);

// Wo and W of one backbone on every set, and their comparison; DGR twice, as the paper reports it:
// "dgr" (its weighted Procrustes alone) and "dgr (s.g)" (with its RANSAC safeguard).
void add_w_wo_rows(const ExperimentOptions& options, const std::vector<ExperimentSet>& sets,
                   const std::string& backbone, const std::filesystem::path& wo,
                   const std::filesystem::path& w, std::vector<ExperimentRow>* rows,
                   std::vector<evaluation::MethodComparison>* comparisons);

}  // namespace gmf::experiments
