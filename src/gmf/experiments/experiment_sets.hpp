// SPDX-License-Identifier: MIT
// The benchmarks a study runs on, each with the registration settings its rows share.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "gmf/core/correspondences.hpp"
#include "gmf/data/datasets/fragment_dataset.hpp"
#include "gmf/evaluation/protocol.hpp"
#include "gmf/experiments/experiment_options.hpp"
#include "gmf/pipeline/register_pair.hpp"

namespace gmf::experiments {

struct ExperimentSet {
    std::filesystem::path root;
    std::string benchmark;
    // The dataset's descriptor and RANSAC settings (RegisterOptions::for_dataset), with the FPFH
    // a prepared cache was made with (prepared.json), so that the rows match what `gmf prepare`
    // computed.
    pipeline::RegisterOptions registration;
};

// options.data's benchmarks (only options.benchmark unless "all"; of a synth root or cache, only
// options.split). IoError naming the data when none is left.
std::vector<ExperimentSet> experiment_sets(const ExperimentOptions& options);

// The protocol (spec §6) of a benchmark name.
evaluation::Protocol experiment_protocol(const std::string& benchmark);

// The first pair of `set` whose two fragments have images, with its FPFH correspondences (from
// options.keypoints); nullopt when there is none.
struct ExperimentPair {
    data::FragmentPair pair;
    Correspondences correspondences;
};
std::optional<ExperimentPair> first_pair_with_images(const ExperimentOptions& options,
                                                     const ExperimentSet& set);

}  // namespace gmf::experiments
