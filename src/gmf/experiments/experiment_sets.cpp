// SPDX-License-Identifier: MIT
#include "gmf/experiments/experiment_sets.hpp"

#include "gmf/core/error.hpp"
#include "gmf/data/datasets/prepared_manifest.hpp"

namespace gmf::experiments {

namespace fs = std::filesystem;

void ExperimentOptions::validate() const {
    require(!data.empty(), "ExperimentOptions.data: empty");
    require(!out.empty(), "ExperimentOptions.out: empty");
    require(ransac_iterations >= 1, "ExperimentOptions.ransac_iterations = ", ransac_iterations,
            ": must be >= 1");
    require(threads >= 0, "ExperimentOptions.threads = ", threads, ": must be >= 0");
    require(!timing_sizes.empty(), "ExperimentOptions.timing_sizes: empty");
    for (int64_t n : timing_sizes) {
        require(n >= 1, "ExperimentOptions.timing_sizes: ", n, " is not a count");
    }
    require(timing_repetitions >= 1, "ExperimentOptions.timing_repetitions = ", timing_repetitions,
            ": must be >= 1");
    require(keypoints != nullptr, "ExperimentOptions.keypoints: null");
    require(train.epochs >= 1 && train.steps_per_epoch >= 1 && train.batch_size >= 1 &&
                train.correspondences >= 1,
            "ExperimentOptions.train: epochs, steps, batch and correspondences must be >= 1");
}

std::vector<ExperimentSet> experiment_sets(const ExperimentOptions& o) {
    std::vector<ExperimentSet> sets;
    if (fs::exists(o.data / "prepared.json")) {
        const data::PreparedManifest m = data::read_prepared_manifest(o.data);
        for (const data::PreparedSet& s : m.sets) {
            // A synth cache holds train/val/test: only the requested split is scored.
            if ((s.label == "train" || s.label == "val" || s.label == "test") && s.label != o.split)
                continue;
            ExperimentSet set{s.root, s.benchmark,
                              pipeline::RegisterOptions::for_dataset(
                                  evaluation::dataset_for_benchmark(s.benchmark))};
            if (m.fpfh) set.registration.fpfh = *m.fpfh;
            sets.push_back(set);
        }
    } else {
        const fs::path root = data::resolve_split(o.data, o.split);
        const auto benches = o.benchmark == "all" ? data::FragmentDataset::benchmarks(root)
                                                  : std::vector<std::string>{o.benchmark};
        for (const auto& b : benches) {
            sets.push_back(
                {root, b, pipeline::RegisterOptions::for_dataset(evaluation::dataset_for_benchmark(b))});
        }
    }
    if (o.benchmark != "all") {
        std::vector<ExperimentSet> kept;
        for (const auto& s : sets) {
            if (s.benchmark == o.benchmark) kept.push_back(s);
        }
        sets = kept;
    }
    if (sets.empty()) {
        throw IoError(o.data.string() + ": no benchmark to evaluate (split '" + o.split + "')");
    }
    return sets;
}

evaluation::Protocol experiment_protocol(const std::string& benchmark) {
    return evaluation::Protocol::for_dataset(evaluation::dataset_for_benchmark(benchmark));
}

std::optional<ExperimentPair> first_pair_with_images(const ExperimentOptions& o,
                                                     const ExperimentSet& set) {
    data::FragmentDatasetOptions fo;
    fo.benchmark = set.benchmark;
    fo.max_pairs = 1;
    fo.with_images_only = true;
    const data::FragmentDataset ds(set.root, fo);
    if (ds.pairs().empty()) return std::nullopt;
    const data::FragmentPair& p = ds.pairs().front();
    const pipeline::RegisterOptions& ro = set.registration;
    return ExperimentPair{p, pipeline::match_keypoints(*o.keypoints->get(p.src_cloud, ro.fpfh),
                                                       *o.keypoints->get(p.tgt_cloud, ro.fpfh), ro)};
}

}  // namespace gmf::experiments
