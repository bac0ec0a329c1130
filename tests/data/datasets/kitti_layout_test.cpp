// SPDX-License-Identifier: MIT
// KITTI pairs written in the fragment layout: FragmentDataset reads back the same pairs with the
// same transforms, scans are voxelised, images are linked, cameras recorded, reruns keep scans.
#include "gmf/data/datasets/kitti_layout.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <random>

#include "gmf/core/error.hpp"
#include "gmf/core/transform.hpp"
#include "gmf/data/datasets/fragment_dataset.hpp"
#include "gmf/io/atomic_file.hpp"
#include "gmf/io/image.hpp"
#include "gmf/io/kitti.hpp"
#include "gmf/io/point_cloud_io.hpp"
#include "test_data.hpp"

namespace gmf::data {
namespace {

namespace fs = std::filesystem;

// Sequence 08 (a test sequence), 13 frames, cam0 moving 1 m per frame forward; scans of 2000
// random points in a 0.4 m cube (so 5 cm voxels merge them into at most 512), image_2 for even
// frames.
fs::path kitti_layout_write_sequence(const fs::path& root, Eigen::Matrix4d* Tr_out) {
    const fs::path dir = root / "sequences" / "08";
    fs::create_directories(dir / "velodyne");
    fs::create_directories(dir / "image_2");
    fs::create_directories(root / "poses");
    Eigen::Matrix4d Tr = Eigen::Matrix4d::Identity();  // cam0 <- velodyne, KITTI's axes
    Tr.block<3, 3>(0, 0) << 0, -1, 0, 0, 0, -1, 1, 0, 0;
    Tr.block<3, 1>(0, 3) << 0.01, -0.08, -0.27;
    *Tr_out = Tr;
    char row[512];
    std::snprintf(row, sizeof row,
                  "P0: 718.856 0 607.1928 0 0 718.856 185.2157 0 0 0 1 0\n"
                  "P1: 718.856 0 607.1928 -386.1448 0 718.856 185.2157 0 0 0 1 0\n"
                  "P2: 718.856 0 607.1928 45.38225 0 718.856 185.2157 -0.1130887 0 0 1 0.003779761\n"
                  "P3: 718.856 0 607.1928 -337.2877 0 718.856 185.2157 2.369057 0 0 1 0.004915215\n"
                  "Tr: %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n",
                  Tr(0, 0), Tr(0, 1), Tr(0, 2), Tr(0, 3), Tr(1, 0), Tr(1, 1), Tr(1, 2), Tr(1, 3),
                  Tr(2, 0), Tr(2, 1), Tr(2, 2), Tr(2, 3));
    io::write_file_atomic(dir / "calib.txt", row);
    std::vector<Eigen::Matrix4d> poses;
    std::mt19937 rng(3);
    std::uniform_int_distribution<int> cell(-1000, 1000);
    ColorImage img;
    img.width = 64;
    img.height = 20;
    img.data.assign(64 * 20 * 3, 90);
    for (int k = 0; k < 13; ++k) {
        Eigen::Matrix4d P = Eigen::Matrix4d::Identity();
        P(2, 3) = k;  // 1 m per frame along cam0's z
        poses.push_back(P);
        io::KittiScan scan;
        for (int n = 0; n < 2000; ++n) {
            scan.cloud.points.emplace_back(2e-4 * cell(rng), 2e-4 * cell(rng), 2e-4 * cell(rng));
        }
        scan.reflectance.assign(scan.cloud.size(), 0.5f);
        char name[32];
        std::snprintf(name, sizeof name, "%06d", k);
        io::write_kitti_bin(dir / "velodyne" / (std::string(name) + ".bin"), scan);
        if (k % 2 == 0) io::write_png(dir / "image_2" / (std::string(name) + ".png"), img);
    }
    io::write_kitti_poses(root / "poses" / "08.txt", poses);
    return root;
}

TEST(KittiLayout, FragmentDatasetReadsBackThePairs) {
    const fs::path scratch = test::scratch_dir();
    Eigen::Matrix4d Tr;
    const fs::path root = kitti_layout_write_sequence(scratch / "kitti", &Tr);
    KittiOdometryOptions ko;
    ko.sequences = {8};
    ko.min_distance = 3.5;
    ko.refine_with_icp = false;
    ko.progress = false;
    const KittiOdometryDataset kitti(root, ko);
    ASSERT_EQ(kitti.pairs().size(), 3u);  // (0,3), (4,7), (8,11)

    KittiLayoutOptions lo;
    lo.progress = false;
    const fs::path out = scratch / "layout";
    const KittiLayoutResult r = write_kitti_layout(kitti, out, lo);
    EXPECT_EQ(r.pairs, 3u);
    EXPECT_EQ(r.scans_written, 6u);
    EXPECT_EQ(r.images, 3u);  // frames 0, 4, 8

    FragmentDatasetOptions fo;
    fo.benchmark = "KITTI";
    const FragmentDataset ds(out, fo);
    ASSERT_EQ(ds.pairs().size(), 3u);
    for (std::size_t n = 0; n < 3; ++n) {
        const KittiPair& kp = kitti.pairs()[n];
        const FragmentPair& fp = ds.pairs()[n];
        EXPECT_EQ(fp.scene, "08");
        EXPECT_EQ(fp.j, kp.src_frame);
        EXPECT_EQ(fp.i, kp.tgt_frame);
        EXPECT_LT((fp.T_gt - kp.T_gt).cwiseAbs().maxCoeff(), 1e-12);
        // 1 m per frame along cam0's z is velodyne x: the later scan sees the earlier one 3 m
        // behind it.
        EXPECT_NEAR(fp.T_gt(0, 3), -3.0, 1e-9);
        EXPECT_EQ(fp.src_image.empty(), kp.src_frame % 2 != 0);
    }
    // Voxel-averaged at 5 cm: the 2000 points of the 0.4 m cube touch at most 9^3 cells (the grid
    // is not aligned with the cube).
    const PointCloud c = io::read_point_cloud(ds.pairs()[0].src_cloud);
    EXPECT_LE(c.size(), 729u);
    EXPECT_GT(c.size(), 300u);
    const std::string camera = io::read_file(out / "fragments" / "08" / "cloud_bin_0.camera.txt");
    EXPECT_NE(camera.find("718.85"), std::string::npos) << camera;

    // A rerun keeps what is there.
    const KittiLayoutResult again = write_kitti_layout(kitti, out, lo);
    EXPECT_EQ(again.scans_written, 0u);
    EXPECT_EQ(again.scans_kept, 6u);

    lo.voxel_size = -1;
    EXPECT_THROW(write_kitti_layout(kitti, out, lo), InvalidArgument);
}

}  // namespace
}  // namespace gmf::data
