// SPDX-License-Identifier: MIT
// KITTI odometry pairs written in the fragment layout that FragmentDataset reads (the layout every
// `gmf prepare` output shares), so one evaluator, trainer and experiment runner serve 3DMatch,
// 3DLoMatch, KITTI and the synthetic data alike:
//   OUT/fragments/<XX>/cloud_bin_<frame>.ply         the scan, voxel-averaged (velodyne frame)
//   OUT/fragments/<XX>/cloud_bin_<frame>.color.png   image_2 of the frame (a link when possible)
//   OUT/fragments/<XX>/cloud_bin_<frame>.camera.txt  T_cam2_velo (4x4) and K of image_2
//   OUT/benchmarks/KITTI/<XX>/gt.log                 i = later frame, j = earlier frame, p_i = T p_j
// Scans stay in their velodyne frame (not the camera's) because the KITTI protocol's TE is
// measured there.
#pragma once

#include <cstddef>
#include <filesystem>

#include "gmf/data/datasets/kitti_odometry.hpp"

namespace gmf::data {

struct KittiLayoutOptions {
    // Scans are stored voxel-averaged at this size: the FPFH voxel of KITTI is 0.3 m (spec §6), so
    // 5 cm keeps every detail the descriptors use at a tenth of the raw file size.
    double voxel_size = 0.05;  // m; 0 keeps the raw scan
    bool images = true;        // link (or copy) image_2 of each frame when present
    bool progress = true;
    void validate() const;  // InvalidArgument naming the field
};

struct KittiLayoutResult {
    std::size_t pairs = 0;
    std::size_t scans_written = 0;  // 0 on a rerun: existing scans are kept
    std::size_t scans_kept = 0;
    std::size_t images = 0;         // frames with an image in the layout
};

// Writes every pair of `dataset` under `out` (atomically, file by file; a scan already there is
// kept, so an interrupted run resumes). Throws IoError naming the file that cannot be read or
// written.
KittiLayoutResult write_kitti_layout(const KittiOdometryDataset& dataset,
                                     const std::filesystem::path& out,
                                     const KittiLayoutOptions& options = {});

}  // namespace gmf::data
