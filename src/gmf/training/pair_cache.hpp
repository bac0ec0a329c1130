// SPDX-License-Identifier: MIT
// Putative correspondences of every fragment pair of a split, prepared once (FPFH is the
// expensive part: seconds per fragment) and cached on disk, one file per pair, so later epochs
// and later runs only read them. Same recipe as `gmf evaluate` (spec §6: FPFH, NN matching on
// all keypoints, not sampled), so the training and test distributions agree.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include "gmf/core/correspondences.hpp"
#include "gmf/correspondence/matching.hpp"
#include "gmf/data/datasets/fragment_dataset.hpp"
#include "gmf/geometry/fpfh.hpp"

namespace gmf::training {

// One fragment pair, ready for sampling: all its putative correspondences and its ground truth.
struct PairSample {
    std::string scene;
    int i = -1;  // target fragment
    int j = -1;  // source fragment
    Eigen::Matrix4d T_gt = Eigen::Matrix4d::Identity();  // T_tgt_src
    double overlap = -1.0;
    bool repeated = false;
    Correspondences correspondences;  // src in fragment j, tgt in fragment i, metres
    // The fragments' reference views (GMF); empty when the dataset has none. Not cached: they
    // come from the dataset layout every time.
    std::filesystem::path src_image, tgt_image;
};

// A pair's sample without its correspondences: names, ground truth, overlap and views.
PairSample pair_sample_without_correspondences(const data::FragmentPair& pair);

struct PrepareOptions {
    geometry::FPFHOptions fpfh;          // spec §6 defaults, as `gmf evaluate`
    correspondence::MatchOptions match;  // NN, not mutual
    // Descriptors read from the caches PointDSC distributes (<descriptor_dir>/<scene>/
    // cloud_bin_<k>_<kind>.npz, data/datasets/descriptor_cache.hpp; kind fpfh or fcgf) instead of
    // FPFH computed here; empty: computed. The matching is the same either way.
    std::filesystem::path descriptor_dir;
    std::string descriptor_kind = "fcgf";
    // Cache root; empty: no cache. Files go to <cache_dir>/<key>/<scene>/<i>_<j>.pt, <key> a hash
    // of the dataset folder and of the options above, so runs that agree share them.
    std::filesystem::path cache_dir;
    std::size_t min_correspondences = 10;  // fewer: the pair is skipped (and counted)
    bool progress = true;                  // a bar on stderr while descriptors are computed
    void validate() const;                 // throws InvalidArgument naming the field
};

struct PreparedPairs {
    std::vector<PairSample> pairs;  // dataset order, minus skipped ones
    std::size_t computed = 0;       // pairs matched now (and written to the cache)
    std::size_t loaded = 0;         // pairs read from the cache
    std::size_t skipped = 0;        // pairs with < min_correspondences
    std::filesystem::path cache_folder;  // <cache_dir>/<key>, empty without a cache
};

// Every pair of `dataset`. A cache file records the sizes and modification times of the two
// clouds it came from; when they changed, the pair is matched again. Throws IoError/FormatError
// naming the file when a cloud or cache file cannot be read.
PreparedPairs prepare_pairs(const data::FragmentDataset& dataset, const PrepareOptions& options);

// GMF needs both views of a pair: IoError "<scene> pair (i, j): no reference image for fragment k
// (<why>)" when either is missing; `why` says who needs it.
void require_views(const PairSample& pair, const std::string& why);

// 3DMatch's test scenes (spec §6): evaluation only, never training or tuning.
bool is_3dmatch_test_scene(const std::string& scene);

}  // namespace gmf::training
