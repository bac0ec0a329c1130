// SPDX-License-Identifier: MIT
// The KITTI odometry benchmark as distributed, read as registration pairs (the FCGF / DGR / PointDSC
// KITTI protocol; PointDSC's KITTI features come from the same pairs and GT, computed the same way):
//   ROOT/sequences/XX/velodyne/NNNNNN.bin   (float32 x y z reflectance, velodyne frame)
//   ROOT/sequences/XX/image_2/NNNNNN.png    (left colour camera; needed only with require_images)
//   ROOT/sequences/XX/calib.txt             (P0..P3, Tr = cam0 <- velodyne)
//   ROOT/poses/XX.txt                        (cam0 of frame k -> cam0 of frame 0, one line per frame)
// A pair registers source = the earlier frame into target = the later frame (FCGF's t0 -> t1), so
// T_gt maps velodyne points of the source scan into the target scan's velodyne frame:
//   T_gt = Tr^-1 * pose[tgt]^-1 * pose[src] * Tr,
// optionally refined by point-to-point ICP on the scans (see KittiOdometryOptions).
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

#include "gmf/core/image.hpp"
#include "gmf/core/point_cloud.hpp"
#include "gmf/io/kitti.hpp"

namespace gmf::data {

// The colour camera image_2 seen from the velodyne. KITTI's odometry P2 is rectified:
// P2 = K [I | b] in cam0 coordinates, so cam2 = cam0 shifted by b = K^-1 * P2(:, 3), and a
// velodyne point p lands at K (Tr p + b).
struct KittiCamera {
    PinholeIntrinsics intrinsics;  // from P2; width/height from the sequence's first image, 0 if unknown
    Eigen::Matrix4d T_cam_velo = Eigen::Matrix4d::Identity();  // velodyne -> cam2: [I b; 0 1] * Tr
};

// From a calib.txt with P2 and Tr; `name` (the file) is named in the FormatError thrown when
// either is missing or P2's left 3x3 is not an upper-triangular K with K(2, 2) = 1.
KittiCamera kitti_image2_camera(const io::KittiCalib& calib, const std::string& name);

struct ImageProjection {
    Eigen::Vector2d uv = Eigen::Vector2d::Zero();  // pixel coords (pixel (x, y) centred at (x, y))
    double depth = 0.0;                            // z in the cam2 frame [m]; <= 0: behind the camera
    bool in_image = false;  // depth > 0 and uv inside [-0.5, w - 0.5) x [-0.5, h - 0.5); when the
                            // image size is unknown (0), depth > 0 alone
};

// Where velodyne point p_velo appears in image_2. uv is left at zero when depth <= 0.
ImageProjection project_to_image2(const KittiCamera& camera, const Eigen::Vector3d& p_velo);

struct KittiPair {
    int sequence = -1;
    int src_frame = -1;  // the earlier frame
    int tgt_frame = -1;  // the later frame
    Eigen::Matrix4d T_gt = Eigen::Matrix4d::Identity();        // src velodyne -> tgt velodyne
    Eigen::Matrix4d T_odometry = Eigen::Matrix4d::Identity();  // from poses and Tr alone
    // Fraction of the voxelised source with a target point within the ICP threshold at T_gt;
    // -1 when ICP refinement is off; 0 when ICP found no such point (T_gt = T_odometry then).
    double icp_fitness = -1.0;
    std::filesystem::path src_scan, tgt_scan;
    std::filesystem::path src_image, tgt_image;  // image_2 files; empty when absent
};

struct KittiSequence {
    int id = -1;
    std::filesystem::path dir;          // ROOT/sequences/XX
    int first_frame = 0, num_frames = 0;  // velodyne scans first_frame .. first_frame + num_frames - 1
    std::vector<Eigen::Matrix4d> poses;  // cam0 poses, one per frame number (at least the scans')
    io::KittiCalib calib;
    KittiCamera camera;                  // image_2; identity extrinsics when calib has no P2
    bool has_camera = false;
};

struct KittiOdometryOptions {
    // FCGF / DGR / PointDSC split files: train 00-05, val 06-07, test 08-10.
    std::string split = "test";
    std::vector<int> sequences;  // empty: the split's sequences

    // Pair rule (FCGF KITTINMPairDataset, DGR MIN_DIST, after 3DFeat-Net): see the .cpp.
    double min_distance = 10.0;  // m between cam0 positions, strictly more
    int window = 100;            // frames searched ahead of the current one, itself included
    // FCGF, DGR and PointDSC drop (sequence 8, 15 -> 58), "problematic"; kept when false.
    bool drop_reference_exclusions = true;
    // FCGF, DGR and PointDSC do not read calib.txt: they hard-code one velodyne -> cam0 for every
    // sequence (kitti_reference_velo_to_cam()). True reproduces their odometry transforms; the
    // default uses each sequence's own Tr, which is what the poses were made with.
    bool reference_velo_to_cam = false;

    // GT refinement as FCGF / DGR / PointDSC: point-to-point ICP from the odometry transform,
    // both scans voxelised first, Open3D's default relative stopping criteria. (They keep one raw
    // point per 5 cm cell, MinkowskiEngine's sparse_quantize; we keep the cell centroids.)
    bool refine_with_icp = true;
    double icp_voxel_size = 0.05;   // m
    double icp_max_correspondence_distance = 0.2;  // m
    int icp_max_iterations = 200;
    // Refined GT is cached here as icp_XX.txt, one per sequence; reused when its header matches
    // these options and every pair's frames, scan sizes and odometry transform match; recomputed
    // (and rewritten) otherwise. Empty: no cache, ICP runs on every construction.
    std::filesystem::path cache_dir;

    bool require_images = false;  // image_2 of every paired frame must exist (IoError naming it)
    bool progress = true;         // a bar over the pairs being refined

    // Throws InvalidArgument naming the field and value.
    void validate() const;
};

// The velodyne -> cam0 the references hard-code, as a 4x4 (the values are those of KITTI raw
// 2011_09_26's calib_velo_to_cam.txt, not of any odometry sequence's calib.txt).
Eigen::Matrix4d kitti_reference_velo_to_cam();

// The sequences of a split name ("train", "val", "test"); InvalidArgument for another name.
std::vector<int> kitti_split_sequences(const std::string& split);

// The reference pair rule on one sequence's cam0 poses, for frames first .. first + count - 1
// (every one a scan); returns (src, tgt) frame numbers in order.
std::vector<std::pair<int, int>> kitti_reference_pairs(const std::vector<Eigen::Matrix4d>& poses,
                                                       int first, int count, double min_distance,
                                                       int window);

class KittiOdometryDataset {
public:
    // Reads the layout, builds the pairs and, with refine_with_icp, refines (or loads) the GT.
    // Throws IoError / FormatError naming the folder or file that is missing or malformed.
    explicit KittiOdometryDataset(std::filesystem::path root, KittiOdometryOptions options = {});

    const std::vector<KittiPair>& pairs() const { return pairs_; }
    const std::vector<KittiSequence>& sequences() const { return sequences_; }
    const KittiSequence& sequence(int id) const;  // InvalidArgument when not loaded
    const std::filesystem::path& root() const { return root_; }

    std::filesystem::path scan_path(int sequence, int frame) const;
    std::filesystem::path image_path(int sequence, int frame) const;
    // The scan's points; FormatError naming the file when it has no point.
    PointCloud load_scan(int sequence, int frame) const;
    ColorImage load_image(int sequence, int frame) const;

private:
    void refine_sequence(const KittiSequence& seq, std::vector<KittiPair*>& pairs) const;

    std::filesystem::path root_;
    KittiOdometryOptions options_;
    std::vector<KittiSequence> sequences_;
    std::vector<KittiPair> pairs_;
};

}  // namespace gmf::data
