// SPDX-License-Identifier: MIT
// `gmf prepare` as a library call (docs/datasets.md): a dataset as distributed becomes the
// fragment layout FragmentDataset reads, plus the cached correspondences, labels and image
// references of every pair, recorded in OUT/prepared.json, so that training, evaluation and the
// experiments read every dataset the same way. Resumable: a rerun reuses what is there.
//   synth              a `gmf synth` root: its splits, in place
//   3dmatch|3dlomatch  a folder in the official test layout (fragments/, benchmarks/), in place
//   3dmatch-rgbd       3DMatch RGB-D scenes (SCENE/seq-XX/frame-*), fused into OUT/layout
//   kitti              the KITTI odometry layout (sequences/, poses/), written into OUT/layout
// The correspondence cache is LibTorch's format (training/pair_cache.hpp), so this runs in
// gmf::torch (prepare_dataset_torch.cpp).
#pragma once

#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include "gmf/core/shard.hpp"

namespace gmf::pipeline {

struct DatasetPreparationOptions {
    std::string dataset;  // synth, 3dmatch, 3dlomatch, 3dmatch-rgbd or kitti
    std::filesystem::path root;
    std::filesystem::path out;  // the cache folder (created)
    std::string benchmark = "all";    // fragment datasets: 3DMatch, 3DLoMatch or all
    std::vector<std::string> splits;  // synth: empty = every split there is
    // fpfh (computed here), or fcgf / fpfh-npz read from PointDSC's .npz caches in
    // descriptor_root/<scene>/cloud_bin_<k>_<kind>.npz.
    std::string descriptors = "fpfh";
    std::filesystem::path descriptor_root;
    std::string image_rule = "reference";  // 3dmatch-rgbd: reference | coverage
    std::string kitti_split = "test";      // kitti: train (00-05), val (06-07), test (08-10)
    std::vector<int> sequences;            // kitti: these instead of the split's
    double voxel = -1;                     // FPFH voxel [m]; <= 0: the dataset's (spec §6)
    // The I-th of N contiguous blocks of each benchmark's pairs (3dmatch-rgbd: of each scene's
    // windows): writes prepared.shard-I-of-N.json; the unsharded call afterwards writes
    // prepared.json from the shards' caches. kitti refuses it (its ICP is cached per sequence).
    Shard shard;
    bool progress = true;
};

// One prepared (layout root, benchmark), as the summary table shows it.
struct PreparedSetSummary {
    std::string label;  // the split, "test", "rgbd" or the kitti split
    std::string benchmark;
    std::size_t pairs = 0, skipped = 0, pairs_with_images = 0;
    double mean_inlier_ratio = 0.0;  // in [0, 1], at the protocol's τ
    double mean_correspondences = 0.0;
};

struct DatasetPreparationResult {
    std::vector<PreparedSetSummary> sets;
    std::filesystem::path manifest;  // prepared.json, or the shard's prepared.shard-I-of-N.json
};

// InvalidArgument for a bad option (naming the flag), IoError/FormatError naming the file or
// folder that is missing or malformed.
DatasetPreparationResult prepare_dataset(const DatasetPreparationOptions& options);

// | data | benchmark | pairs | skipped | mean inlier ratio (%) | mean correspondences | pairs
// with images |, one row per set.
std::string preparation_table(const DatasetPreparationResult& result);

}  // namespace gmf::pipeline
