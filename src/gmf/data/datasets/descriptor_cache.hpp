// SPDX-License-Identifier: MIT
// The per-fragment descriptor caches PointDSC distributes and reads (its misc/cal_fpfh.py and
// misc/cal_fcgf.py write them, datasets/ThreeDMatch.py and datasets/KITTI.py read them):
//
//   3DMatch / 3DLoMatch test:  <dir>/<scene>/cloud_bin_<k>_<kind>.npz, kind = fpfh | fcgf
//     (PointDSC's <dir> is ROOT/fragments, next to the fragments' .ply files; its training
//     caches ROOT/threedmatch_feat/<name>_<kind>.npz hold the same three arrays)
//       points   M x 3 float32  the whole fragment as read from cloud_bin_<k>.ply
//       xyz      N x 3 float32  the keypoints: the voxel-downsampled points (FPFH) or the points
//                               kept by FCGF's sparse quantisation, one per descriptor row
//       feature  N x D float32  one descriptor per keypoint (FPFH D = 33, FCGF D = 32)
//     PointDSC pairs `feature` with `xyz`; `points` is not used for matching.
//   KITTI: one file per pair, <root>/<kind>_<split>/drive<d>-pair<t0>_<t1>.npz, with
//       xyz0, xyz1 (float32), features0, features1 (float32), gt_trans (4 x 4, float64)
//     where gt_trans maps xyz0 into xyz1's frame (PointDSC warps xyz0 by it and compares with
//     xyz1 to label inliers).
//
// FPFH rows are stored raw; PointDSC divides each by (its L2 norm + 1e-6) when loading, which
// DescriptorCacheOptions::l2_normalize reproduces. FCGF rows are already unit length.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "gmf/core/point_cloud.hpp"
#include "gmf/geometry/kdtree.hpp"

namespace gmf::data {

enum class DescriptorKind { FPFH, FCGF };

// "fpfh" / "fcgf", as in PointDSC's file names.
std::string to_string(DescriptorKind kind);
// Accepts "fpfh" / "fcgf" in any case; anything else throws InvalidArgument.
DescriptorKind parse_descriptor_kind(const std::string& text);

struct DescriptorCacheOptions {
    // Divide every feature row by (||row|| + 1e-6), as PointDSC's loaders do for FPFH.
    bool l2_normalize = false;
};

// One fragment's cache.
struct DescriptorFrame {
    PointCloud keypoints;             // N points: 'xyz', or 'points' when the file has no 'xyz'
    geometry::Descriptors features;   // N x D, row i describes keypoints.points[i]
    PointCloud cloud;                 // 'points' when the file also has 'xyz' (M points); else empty
    std::filesystem::path path;
};

// Reads and checks one cache file: 'feature' present, N > 0, D > 0, keypoints N x 3 with the same
// N as the features, every value finite (an Open3D FPFH of an isolated point is finite zeros, so a
// NaN means a broken file). Errors are FormatError naming the file (and the array).
DescriptorFrame read_descriptor_file(const std::filesystem::path& path,
                                     const DescriptorCacheOptions& options = {});
// Writes PointDSC's layout: 'points' (only when frame.cloud is not empty), 'xyz', 'feature', all
// float32, as an uncompressed .npz (atomic). Throws InvalidArgument when the frame is not
// consistent (row counts differ, N = 0 or D = 0).
void write_descriptor_file(const std::filesystem::path& path, const DescriptorFrame& frame);

class DescriptorCache {
   public:
    // `dir` holds one folder per scene. Throws IoError when it is not a directory.
    DescriptorCache(std::filesystem::path dir, DescriptorKind kind,
                    DescriptorCacheOptions options = {});

    // <dir>/<scene>/cloud_bin_<k>_<kind>.npz (whether or not it exists).
    std::filesystem::path path(const std::string& scene, int k) const;
    bool contains(const std::string& scene, int k) const;
    // The fragment indices k with a cache of this kind in the scene, ascending.
    std::vector<int> fragments(const std::string& scene) const;

    // read_descriptor_file, plus: every file of a scene must have the same D as the first one
    // loaded from it (FormatError naming both files and both widths). Thread-safe.
    DescriptorFrame load(const std::string& scene, int k) const;

    const std::filesystem::path& dir() const { return dir_; }
    DescriptorKind kind() const { return kind_; }

   private:
    struct SceneDims {
        std::mutex mutex;
        std::map<std::string, std::pair<Eigen::Index, std::filesystem::path>> dims;
    };
    std::filesystem::path dir_;
    DescriptorKind kind_;
    DescriptorCacheOptions options_;
    std::shared_ptr<SceneDims> scene_dims_;
};

// The kinds with at least one cloud_bin_<k>_<kind>.npz in <dir>/<scene> (FPFH before FCGF); empty
// when the folder is missing.
std::vector<DescriptorKind> descriptor_kinds_present(const std::filesystem::path& dir,
                                                     const std::string& scene);

// A PointDSC KITTI pair cache.
struct KittiPairCache {
    int drive = -1, t0 = -1, t1 = -1;  // from the file name; -1 when it does not follow it
    DescriptorFrame source;            // xyz0 / features0
    DescriptorFrame target;            // xyz1 / features1
    Eigen::Matrix4d T_tgt_src = Eigen::Matrix4d::Identity();  // gt_trans: xyz0 -> xyz1's frame
    std::filesystem::path path;
};
KittiPairCache read_kitti_pair_cache(const std::filesystem::path& path,
                                     const DescriptorCacheOptions& options = {});
// Writes xyz0, xyz1, features0, features1 (float32) and gt_trans (float64), uncompressed.
void write_kitti_pair_cache(const std::filesystem::path& path, const KittiPairCache& pair);
// The pair files of <root>/<kind>_<split>/, sorted by (drive, t0, t1); IoError when the folder
// is missing.
std::vector<std::filesystem::path> kitti_pair_caches(const std::filesystem::path& root,
                                                     DescriptorKind kind,
                                                     const std::string& split);

}  // namespace gmf::data
