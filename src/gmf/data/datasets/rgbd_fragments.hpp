// SPDX-License-Identifier: MIT
// 3DMatch-style fragments from RGB-D sequences (spec §6), written in the layout FragmentDataset
// reads, so that `gmf evaluate` runs on the output directly.
//
// Input, 3DMatch's training layout: SCENE/camera-intrinsics.txt (3x3 K) and SCENE/seq-XX/ with
// frame-XXXXXX.{color.png|color.jpg, depth.png (uint16, mm, 0 = invalid), pose.txt (4x4
// camera -> world)}. Output under OUT, in fragments/<scene>/:
//   cloud_bin_<k>.ply          TSDF surface in the reference camera's frame
//   cloud_bin_<k>.color.<ext>  the fragment's image (a copy of one frame's file)
//   cloud_bin_<k>.pose.txt     fragment frame -> world (the reference frame's pose)
//   cloud_bin_<k>.json         sequence, frames, image frame and rule, settings
//   camera-intrinsics.txt
// and benchmarks/{3DMatch,3DLoMatch}/<scene>/{gt.log, gt_overlap.log} (fragment_overlap.hpp).
//
// Windows, as 3DMatch's depth-fusion/fuseSceneFragments.m cuts them: window w of a sequence holds
// frame indices [F w, F w + F) (F = frames_per_fragment, 50), whichever of them exist; its first
// present frame is the reference, whose camera frame the fragment is expressed in. Fragments are
// numbered across sequences in name order: k = w + (windows of the earlier sequences), where a
// sequence has (last frame index) / F + 1 windows. For complete sequences this is 3DMatch's own
// numbering (7-scenes-redkitchen: 3 sequences of 1000 frames give cloud_bin_0..59).
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include "gmf/core/point_cloud.hpp"
#include "gmf/core/shard.hpp"
#include "gmf/data/datasets/fragment_overlap.hpp"

namespace gmf::data {

// Which frame of a window becomes the fragment's image.
enum class FragmentImageRule {
    kReference,  // the reference (first) frame: the image's camera is the fragment's frame
    kCoverage,   // the frame that sees most fragment points; ties go to the earliest frame
};
std::string to_string(FragmentImageRule rule);  // "reference", "coverage"
// InvalidArgument listing the accepted names otherwise.
FragmentImageRule parse_fragment_image_rule(const std::string& name);

struct RgbdFragmentOptions {
    // Windows (fuseSceneFragments.m: numFramesPerFrag = 50).
    int frames_per_fragment = 50;
    int max_sequences = 0;       // 0: every seq-* folder (3DMatch's test scenes used <= 3)
    std::vector<int> fragments;  // build only these k (each window must have frames); empty: all
    // `gmf prepare --shard I/N`: fuse only this block of the windows above (core/shard.hpp). The
    // pairs and benchmark files need every fragment: they are made only when the other windows'
    // fragments are already there (fused by the other shards), and skipped otherwise
    // (RgbdFragmentsResult::complete), so a second sharded pass, or one unsharded run, makes them.
    Shard shard;
    std::string scene_name;      // empty: the scene folder's name

    // TSDF fusion. 3DMatch fused at voxelSize 0.006 m with truncMargin 5 voxels = 0.03 m and
    // dropped depths beyond 6 m (depth-fusion/utils.hpp ReadDepth); its 500^3 grid started at
    // (-1.5, -1.5, 0.5) m in the reference camera, so fragments lie in x, y in [-1.5, 1.5] m and
    // z in [0.5, 3.5] m (crop_to_volume keeps that box).
    double voxel_size = 0.006;        // [m]
    double sdf_trunc = 0.03;          // [m]
    double depth_trunc = 6.0;         // [m] larger depths are invalid; 0 = no cut
    double depth_scale = 1000.0;      // stored depth value per metre
    int volume_unit_resolution = 16;  // Open3D ScalableTSDFVolume defaults
    int depth_sampling_stride = 4;
    bool crop_to_volume = true;
    Eigen::Vector3d volume_min{-1.5, -1.5, 0.5};  // [m], reference camera frame
    Eigen::Vector3d volume_max{1.5, 1.5, 3.5};
    bool with_color = false;  // 3DMatch's fragments are xyz only (and 7-Scenes' colour is
                              // not registered to its depth)

    // The fragment's image.
    FragmentImageRule image_rule = FragmentImageRule::kReference;
    double coverage_tolerance = 0.03;  // [m] a point is seen when z <= depth(u, v) + tolerance

    // Pairs (see fragment_overlap). 3DMatch: overlap > 0.3; 3DLoMatch: 0.1 <= overlap <= 0.3.
    double overlap_voxel = 0.01;   // [m] both fragments are voxel-averaged first
    double overlap_radius = 0.03;  // [m]
    double match_min_overlap = 0.3;
    double lomatch_min_overlap = 0.1;

    bool progress = true;

    // InvalidArgument naming the field and its value.
    void validate() const;
};

struct RgbdFragment {
    int index = -1;           // k of cloud_bin_<k>
    std::string sequence;     // "seq-01"
    std::vector<int> frames;  // frame indices fused, ascending; frames[0] is the reference
    int image_frame = -1;     // the frame whose colour is cloud_bin_<k>.color.<ext>
    std::size_t points = 0;
    Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();  // fragment frame -> world
    bool built = false;  // false: kept from an earlier run with the same settings
};

struct RgbdFragmentPair {
    int i = -1;
    int j = -1;                                           // i < j
    Eigen::Matrix4d T_i_j = Eigen::Matrix4d::Identity();  // p_i = T_i_j p_j
    FragmentOverlap overlap;
    std::string benchmark;  // "3DMatch", "3DLoMatch" or empty (below lomatch_min_overlap)
};

struct RgbdFragmentsResult {
    std::string scene;
    int n_fragments = 0;                  // gt.log's n: the number of windows (max k + 1)
    std::vector<RgbdFragment> fragments;  // ascending k
    std::size_t built = 0;
    std::size_t kept = 0;
    std::vector<RgbdFragmentPair> pairs;  // every i < j, in (i, j) order
    std::size_t match_pairs = 0;          // in benchmarks/3DMatch
    std::size_t lomatch_pairs = 0;        // in benchmarks/3DLoMatch
    std::size_t files_written = 0;        // 0 on a rerun with nothing to do
    // Sharded calls: windows of other shards whose fragments are not there yet. When > 0, the
    // call made no pairs and wrote no benchmark file (complete = false).
    std::size_t missing = 0;
    bool complete = true;
};

// Builds (or resumes) the fragments of one scene and its two benchmarks. A fragment whose
// cloud_bin_<k>.json records the same sequence, frames and settings, and whose files exist, is
// kept; the benchmark files and camera-intrinsics.txt are rewritten only when their content
// changes. Every file is written atomically, cloud_bin_<k>.json last. Pairs are those of the
// fragments of this call (options.fragments narrows them). Windows are fused in parallel, one per
// OpenMP thread, each holding one TSDF volume (two redkitchen frames per window at 6 mm: 0.9 GB
// peak on 2 threads).
// Errors name the file: IoError for a missing camera-intrinsics.txt, no seq-* folder, a sequence
// without frames, or a frame lacking its colour, depth or pose file; FormatError for a depth image
// whose size differs from its colour image or from the scene's first frame, a non-finite or
// non-rigid pose, or a window whose fusion gives no points; InvalidArgument for bad options and a
// requested fragment whose window has no frames.
RgbdFragmentsResult build_fragments(const std::filesystem::path& scene_dir,
                                    const std::filesystem::path& out_root,
                                    const RgbdFragmentOptions& options = {});

}  // namespace gmf::data
