// SPDX-License-Identifier: MIT
// A fragment benchmark in the official 3DMatch test layout, which our synthetic generator also writes:
//   ROOT/fragments/<scene>/cloud_bin_<k>.ply            (+ optional cloud_bin_<k>.color.{png,jpg},
//                                                         cloud_bin_<k>.pose.txt, camera-intrinsics.txt)
//   ROOT/benchmarks/<benchmark>/<scene>/gt.log           (i j n + T, p_i = T p_j)
//   ROOT/benchmarks/<benchmark>/<scene>/gt_overlap.log   (optional)
//   ROOT/benchmarks/<benchmark>/<scene>/pairs.csv        (optional, synthetic: i,j,overlap,repeated)
// A pair (i, j) is registered with source = fragment j and target = fragment i, so that
// T_tgt_src = T of gt.log.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

#include "gmf/core/shard.hpp"

namespace gmf::data {

struct FragmentPair {
    std::string scene;
    int i = -1;                 // target fragment
    int j = -1;                 // source fragment
    Eigen::Matrix4d T_gt;       // maps fragment j into fragment i's frame
    double overlap = -1.0;      // -1 when the benchmark gives none
    bool repeated = false;      // synthetic only: the overlap holds repeated identical geometry
    std::filesystem::path src_cloud, tgt_cloud;  // fragments j and i
    std::filesystem::path src_image, tgt_image;  // reference colour images; empty when absent
};

struct FragmentDatasetOptions {
    std::string benchmark = "3DMatch";  // folder under ROOT/benchmarks (3DMatch, 3DLoMatch)
    std::vector<std::string> scenes;    // empty: every scene of the benchmark
    std::size_t max_pairs = 0;          // 0: all; otherwise the first max_pairs in scene order
    bool with_images_only = false;      // keep only pairs whose two fragments have a colour image
    // `gmf evaluate --shard I/N`, `gmf prepare --shard I/N`: this block of the pairs above
    // (core/shard.hpp), so that a scene's pairs stay together (its descriptors are computed once).
    Shard shard;
};

class FragmentDataset {
public:
    // Throws IoError/FormatError naming the folder or file that is missing or malformed.
    FragmentDataset(std::filesystem::path root, FragmentDatasetOptions options = {});

    const std::vector<FragmentPair>& pairs() const { return pairs_; }
    const std::vector<std::string>& scenes() const { return scenes_; }
    const std::filesystem::path& root() const { return root_; }
    std::filesystem::path fragment_path(const std::string& scene, int k) const;

    // The benchmarks present under ROOT/benchmarks, sorted.
    static std::vector<std::string> benchmarks(const std::filesystem::path& root);

private:
    void read_pairs(const std::filesystem::path& bench_dir);

    std::filesystem::path root_;
    FragmentDatasetOptions options_;
    std::vector<std::string> scenes_;
    std::vector<FragmentPair> pairs_;
};

// A dataset written by `gmf synth` has ROOT/dataset.json and one layout per split folder; this
// returns ROOT/<split> for such a root, and `root` itself when it already is a layout root.
std::filesystem::path resolve_split(const std::filesystem::path& root, const std::string& split);

}  // namespace gmf::data
