// SPDX-License-Identifier: MIT
#include "gmf/data/datasets/kitti_odometry.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <algorithm>
#include <cstdio>
#include <random>

#include "gmf/core/error.hpp"
#include "gmf/core/transform.hpp"
#include "gmf/io/atomic_file.hpp"
#include "gmf/io/image.hpp"
#include "gmf/io/kitti.hpp"
#include "test_data.hpp"

namespace fs = std::filesystem;
using gmf::data::KittiOdometryDataset;
using gmf::data::KittiOdometryOptions;

namespace {

constexpr double kPi = 3.14159265358979323846;

Eigen::Matrix3d rot(const Eigen::Vector3d& axis, double angle) {
    return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
}

// Tr (cam0 <- velodyne) close to KITTI's: x_cam = -y_velo, y_cam = -z_velo, z_cam = x_velo, with a
// small extra rotation so that no axis is exact; an exact rotation, so Tr^-1 is exact too.
Eigen::Matrix4d make_Tr() {
    Eigen::Matrix3d R0;
    R0 << 0, -1, 0, 0, 0, -1, 1, 0, 0;
    return gmf::make_transform(rot({0.3, -1.0, 0.2}, 0.012) * R0,
                               Eigen::Vector3d(-0.004, -0.076, -0.27));
}

std::string row12(const Eigen::Matrix<double, 3, 4>& m) {
    std::string s;
    char buf[40];
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 4; ++c) {
            std::snprintf(buf, sizeof buf, " %.17g", m(r, c));
            s += buf;
        }
    return s;
}

// calib.txt in the odometry spelling: P0..P3 of sequences 00-02 and our Tr.
void write_calib(const fs::path& path, const Eigen::Matrix4d& Tr) {
    Eigen::Matrix<double, 3, 4> P0, P2;
    P0 << 718.856, 0, 607.1928, 0, 0, 718.856, 185.2157, 0, 0, 0, 1, 0;
    P2 << 718.856, 0, 607.1928, 45.38225, 0, 718.856, 185.2157, -0.1130887, 0, 0, 1, 0.003779761;
    Eigen::Matrix<double, 3, 4> P1 = P0, P3 = P2;
    P1(0, 3) = -386.1448;
    P3(0, 3) = -337.2877;
    gmf::io::write_file_atomic(path, "P0:" + row12(P0) + "\nP1:" + row12(P1) + "\nP2:" + row12(P2) +
                                         "\nP3:" + row12(P3) + "\nTr:" + row12(Tr.topRows<3>()) +
                                         "\n");
}

// A corridor in the velodyne frame of frame 0: ground at z = -1.73, walls at y = +-9, poles
// of radius 0.15 m every 5 m and the ends of parked cars (these fix the motion along the corridor). Each frame samples its
// own jittered points within 20 m, as a LiDAR never sees the same points twice.
gmf::io::KittiScan sample_scan(const Eigen::Matrix4d& W_velo, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> jitter(-0.5, 0.5);
    const Eigen::Vector3d c = W_velo.topRightCorner<3, 1>();
    std::vector<Eigen::Vector3d> world;
    const double s = 0.3, zg = -1.73, ztop = 2.5, range = 20.0;
    for (double x = std::floor(c.x() - range); x < c.x() + range; x += s) {
        for (double y = -9.0; y < 9.0; y += s) {
            world.emplace_back(x + s * jitter(rng), y + s * jitter(rng), zg);
        }
        for (double z = zg; z < ztop; z += s) {
            for (double wy : {-9.0, 9.0}) world.emplace_back(x + s * jitter(rng), wy, z + s * jitter(rng));
        }
    }
    for (int i = -4; i < 16; ++i) {
        const double px = 2.5 + 5.0 * i, py = (i % 2 == 0) ? 5.0 : -4.0;
        if (std::abs(px - c.x()) > range) continue;
        for (double z = zg; z < ztop; z += 0.15) {
            for (int a = 0; a < 10; ++a) {
                const double ang = 2 * kPi * (a + jitter(rng)) / 10.0;
                world.emplace_back(px + 0.15 * std::cos(ang), py + 0.15 * std::sin(ang),
                                   z + 0.15 * jitter(rng));
            }
        }
    }
    // Parked cars (4 x 1.8 x 1.5 m boxes): their front and back faces fix the motion along the
    // corridor far better than the thin poles.
    for (int i = -4; i < 12; ++i) {
        const double bx = 1.0 + 6.5 * i, by = (i % 2 == 0) ? -6.5 : 7.0;
        if (std::abs(bx - c.x()) > range) continue;
        for (double v = 0.0; v < 1.5; v += 0.15) {
            for (double u = -0.9; u < 0.9; u += 0.15) {
                for (double fx : {-2.0, 2.0}) {
                    world.emplace_back(bx + fx, by + u + 0.15 * jitter(rng), zg + v + 0.15 * jitter(rng));
                }
            }
        }
    }
    const Eigen::Matrix4d inv = gmf::inverse_rigid(W_velo);
    gmf::io::KittiScan scan;
    for (const auto& p : world) scan.cloud.points.push_back(gmf::apply(inv, p));
    scan.reflectance.assign(scan.cloud.size(), 0.5f);
    return scan;
}

struct Synthetic {
    fs::path root;
    Eigen::Matrix4d Tr;
    std::vector<Eigen::Matrix4d> cam_poses;   // the true cam0 poses
    std::vector<Eigen::Matrix4d> velo_poses;  // velodyne k -> velodyne 0
};

// The true velodyne-frame transform of pair (i -> j), from the trajectory itself.
Eigen::Matrix4d true_T(const Synthetic& s, int i, int j) {
    return gmf::inverse_rigid(s.velo_poses[j]) * s.velo_poses[i];
}

// Sequence `seq`, `frames` frames: cam0 moves 1 m per frame along its z (forward) exactly, so that
// the distances between frames are whole metres, and yaws by up to ~1 degree.
// Frames listed in `dense` get a sampled scan; the others one point (enough for the pair rule).
Synthetic write_sequence(const fs::path& root, int seq, int frames,
                         const std::vector<int>& dense = {}) {
    Synthetic s;
    s.root = root;
    s.Tr = make_Tr();
    char name[8];
    std::snprintf(name, sizeof name, "%02d", seq);
    const fs::path dir = root / "sequences" / name;
    fs::create_directories(dir / "velodyne");
    fs::create_directories(root / "poses");
    write_calib(dir / "calib.txt", s.Tr);
    for (int k = 0; k < frames; ++k) {
        const double yaw = 0.017 * std::sin(k / 5.0);
        s.cam_poses.push_back(gmf::make_transform(rot({0, 1, 0}, yaw), Eigen::Vector3d(0, 0, k)));
        s.velo_poses.push_back(gmf::inverse_rigid(s.Tr) * s.cam_poses.back() * s.Tr);
        char f[16];
        std::snprintf(f, sizeof f, "%06d.bin", k);
        gmf::io::KittiScan scan;
        if (std::find(dense.begin(), dense.end(), k) != dense.end()) {
            scan = sample_scan(s.velo_poses.back(), 1000u + unsigned(k));
        } else {
            scan.cloud.points = {Eigen::Vector3d(1, 2, 3)};
        }
        gmf::io::write_kitti_bin(dir / "velodyne" / f, scan);
    }
    gmf::io::write_kitti_poses(root / "poses" / (std::string(name) + ".txt"), s.cam_poses);
    return s;
}

double rot_err_deg(const Eigen::Matrix4d& A, const Eigen::Matrix4d& B) {
    const Eigen::Matrix3d d = A.topLeftCorner<3, 3>() * B.topLeftCorner<3, 3>().transpose();
    return std::acos(std::clamp((d.trace() - 1.0) / 2.0, -1.0, 1.0)) * 180.0 / kPi;
}
double trans_err(const Eigen::Matrix4d& A, const Eigen::Matrix4d& B) {
    return (A.topRightCorner<3, 1>() - B.topRightCorner<3, 1>()).norm();
}

using Pairs = std::vector<std::pair<int, int>>;
Pairs frames_of(const KittiOdometryDataset& ds) {
    Pairs out;
    for (const auto& p : ds.pairs()) out.emplace_back(p.src_frame, p.tgt_frame);
    return out;
}

KittiOdometryOptions no_icp(int seq) {
    KittiOdometryOptions o;
    o.sequences = {seq};
    o.refine_with_icp = false;
    o.progress = false;
    return o;
}

template <class E, class F>
std::string error_of(F&& f) {
    try {
        f();
    } catch (const E& e) {
        return e.what();
    } catch (const std::exception& e) {
        return std::string("wrong exception type: ") + e.what();
    }
    return "no exception";
}

}  // namespace

TEST(KittiOdometry, SplitDefaultsAreFcgfs) {
    EXPECT_EQ(gmf::data::kitti_split_sequences("train"), (std::vector<int>{0, 1, 2, 3, 4, 5}));
    EXPECT_EQ(gmf::data::kitti_split_sequences("val"), (std::vector<int>{6, 7}));
    EXPECT_EQ(gmf::data::kitti_split_sequences("test"), (std::vector<int>{8, 9, 10}));
    EXPECT_THROW(gmf::data::kitti_split_sequences("trainval"), gmf::InvalidArgument);
    EXPECT_EQ(KittiOdometryOptions{}.split, "test");

    // Default options read the test split: with only sequence 08 present, 09 is the one missing.
    const fs::path root = gmf::test::scratch_dir();
    write_sequence(root, 8, 3);
    KittiOdometryOptions o;
    o.refine_with_icp = false;
    const std::string e = error_of<gmf::IoError>([&] { KittiOdometryDataset ds(root, o); });
    EXPECT_NE(e.find((root / "sequences" / "09").string()), std::string::npos) << e;
    EXPECT_NE(e.find("no such sequence folder"), std::string::npos) << e;
}

TEST(KittiOdometry, PairRuleIsTheReferences) {
    const fs::path root = gmf::test::scratch_dir();
    write_sequence(root, 3, 40);
    // 1 m per frame: from 0 the first frame more than 10 m away is 11, the pair is (0, 10) and
    // the search goes on from 11; frames 33..39 have no frame 10 m ahead.
    EXPECT_EQ(frames_of(KittiOdometryDataset(root, no_icp(3))), (Pairs{{0, 10}, {11, 21}, {22, 32}}));

    KittiOdometryOptions o = no_icp(3);
    o.min_distance = 3.5;
    Pairs expect;
    for (int s = 0; s + 3 <= 35; s += 4) expect.emplace_back(s, s + 3);
    EXPECT_EQ(frames_of(KittiOdometryDataset(root, o)), expect);  // (0,3) (4,7) .. (32,35)

    // The window includes the current frame: 11 m ahead needs a window of 12.
    o.min_distance = 10.0;
    o.window = 11;
    EXPECT_TRUE(KittiOdometryDataset(root, o).pairs().empty());
    o.window = 12;
    EXPECT_EQ(frames_of(KittiOdometryDataset(root, o)).size(), 3u);
}

TEST(KittiOdometry, ReferenceExclusionOfSequence8) {
    // Positions built so that the rule gives (0, 14) then (15, 58), FCGF/DGR's "problematic" pair.
    std::vector<Eigen::Matrix4d> poses(60, Eigen::Matrix4d::Identity());
    poses[15](2, 3) = 10.5;
    for (int k = 16; k <= 58; ++k) poses[k](2, 3) = 10.5 + 0.2 * (k - 15);
    poses[59](2, 3) = 25.0;
    const Pairs pairs = gmf::data::kitti_reference_pairs(poses, 0, 60, 10.0, 100);
    EXPECT_EQ(pairs, (Pairs{{0, 14}, {15, 58}}));

    const fs::path root = gmf::test::scratch_dir();
    write_sequence(root, 8, 60);
    gmf::io::write_kitti_poses(root / "poses/08.txt", poses);
    EXPECT_EQ(frames_of(KittiOdometryDataset(root, no_icp(8))), (Pairs{{0, 14}}));
    KittiOdometryOptions o = no_icp(8);
    o.drop_reference_exclusions = false;
    EXPECT_EQ(frames_of(KittiOdometryDataset(root, o)), pairs);
}

TEST(KittiOdometry, TransformsMatchTheTrajectory) {
    const fs::path root = gmf::test::scratch_dir();
    const Synthetic s = write_sequence(root, 5, 40);
    const KittiOdometryDataset ds(root, no_icp(5));
    ASSERT_EQ(ds.pairs().size(), 3u);
    EXPECT_EQ(ds.pairs()[0].src_scan, root / "sequences/05/velodyne/000000.bin");
    EXPECT_EQ(ds.pairs()[0].tgt_scan, root / "sequences/05/velodyne/000010.bin");
    double worst = 0.0;
    for (const auto& p : ds.pairs()) {
        worst = std::max(worst,
                         (p.T_odometry - true_T(s, p.src_frame, p.tgt_frame)).cwiseAbs().maxCoeff());
        EXPECT_EQ(p.T_gt, p.T_odometry);
        EXPECT_EQ(p.icp_fitness, -1.0);
    }
    std::printf("[ numbers  ] odometry transform vs trajectory: max |dT| = %.3g\n", worst);
    EXPECT_LT(worst, 1e-9);
    // The car moves forward (+x in the velodyne frame) by 10 m, so the scene moves back by ~10 m.
    EXPECT_NEAR(ds.pairs()[0].T_odometry(0, 3), -10.0, 0.3);

    // The references' fixed velodyne -> cam0 instead of calib.txt's Tr.
    KittiOdometryOptions o = no_icp(5);
    o.reference_velo_to_cam = true;
    const auto& q = KittiOdometryDataset(root, o).pairs()[1];
    const Eigen::Matrix4d V = gmf::data::kitti_reference_velo_to_cam();
    EXPECT_DOUBLE_EQ(V(2, 0), 9.998621e-01);
    EXPECT_DOUBLE_EQ(V(2, 3), -2.717806e-01);
    const Eigen::Matrix4d expect = V.inverse() * s.cam_poses[21].inverse() * s.cam_poses[11] * V;
    EXPECT_LT((q.T_odometry - expect).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_GT((q.T_odometry - ds.pairs()[1].T_odometry).cwiseAbs().maxCoeff(), 1e-4);
}

TEST(KittiOdometry, IcpRefinementFixesPerturbedPosesAndIsCached) {
    const fs::path root = gmf::test::scratch_dir();
    const Synthetic s = write_sequence(root, 0, 23, {0, 10, 11, 21});
    // Perturb the target frames' poses by ~15 cm and 0.3 degrees, inside the reference's 0.2 m
    // ICP basin; moving them back along z keeps the pair rule's distances below 10 m.
    std::vector<Eigen::Matrix4d> noisy = s.cam_poses;
    const Eigen::Vector3d dt[2] = {{0.08, 0.04, -0.12}, {-0.09, 0.03, -0.10}};
    const Eigen::Vector3d ax[2] = {{0.2, 1, 0.1}, {1, 0.5, -0.4}};
    const int tgt[2] = {10, 21};
    for (int k = 0; k < 2; ++k) {
        noisy[tgt[k]] = noisy[tgt[k]] * gmf::make_transform(rot(ax[k], 0.3 * kPi / 180.0), dt[k]);
    }
    gmf::io::write_kitti_poses(root / "poses/00.txt", noisy);

    KittiOdometryOptions o;
    o.sequences = {0};
    o.progress = false;
    o.cache_dir = root / "icp_cache";
    const auto t0 = std::chrono::steady_clock::now();
    const KittiOdometryDataset ds(root, o);
    const double secs =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ASSERT_EQ(frames_of(ds), (Pairs{{0, 10}, {11, 21}}));
    double before_t = 1e9, before_r = 1e9, after_t = 0, after_r = 0;
    for (const auto& p : ds.pairs()) {
        const Eigen::Matrix4d T = true_T(s, p.src_frame, p.tgt_frame);
        before_t = std::min(before_t, trans_err(p.T_odometry, T));
        before_r = std::min(before_r, rot_err_deg(p.T_odometry, T));
        after_t = std::max(after_t, trans_err(p.T_gt, T));
        after_r = std::max(after_r, rot_err_deg(p.T_gt, T));
        EXPECT_GT(p.icp_fitness, 0.5);
    }
    std::printf("[ numbers  ] ICP (0.05 m voxels, 0.2 m, point-to-point), 2 pairs in %.2f s: "
                "error before >= %.3f m / %.3f deg, after <= %.4f m / %.4f deg\n",
                secs, before_t, before_r, after_t, after_r);
    EXPECT_GT(before_t, 0.1);
    EXPECT_GT(before_r, 0.25);
    EXPECT_LT(after_t, 0.02);
    EXPECT_LT(after_r, 0.05);

    // The cache is reused: a hand-edited value in it comes back.
    const fs::path cache = o.cache_dir / "icp_00.txt";
    ASSERT_TRUE(fs::is_regular_file(cache));
    std::string text = gmf::io::read_file(cache);
    // The fitness of the first pair is the 5th field of the first row, after the 2-line header.
    std::size_t b = text.find('\n', text.find("point_to_point")) + 1;
    for (int f = 0; f < 4; ++f) b = text.find(' ', b) + 1;
    text.replace(b, text.find(' ', b) - b, "0.123");
    gmf::io::write_file_atomic(cache, text);
    EXPECT_EQ(KittiOdometryDataset(root, o).pairs()[0].icp_fitness, 0.123);
    // Other ICP settings: recomputed, and the cache rewritten.
    o.icp_max_iterations = 5;  // few: only whether it reran matters here
    EXPECT_NE(KittiOdometryDataset(root, o).pairs()[0].icp_fitness, 0.123);
    EXPECT_NE(gmf::io::read_file(cache).find("max_iterations 5"), std::string::npos);
    // Changed poses: recomputed as well.
    gmf::io::write_kitti_poses(root / "poses/00.txt", s.cam_poses);
    const KittiOdometryDataset exact(root, o);
    for (const auto& p : exact.pairs()) {
        EXPECT_LT(trans_err(p.T_odometry, true_T(s, p.src_frame, p.tgt_frame)), 1e-9);
        EXPECT_LT(trans_err(p.T_gt, true_T(s, p.src_frame, p.tgt_frame)), 0.02);
    }
}

TEST(KittiOdometry, Image2ProjectionOfAHandComputedPoint) {
    const fs::path calib_path =
        gmf::test::real_data("kitti_format_samples/image_2_calibanything/calibanything_kitti_1_calib.txt");
    GMF_REQUIRE_DATA(calib_path);
    const auto calib = gmf::io::read_kitti_calib(calib_path);
    gmf::data::KittiCamera cam = gmf::data::kitti_image2_camera(calib, calib_path.string());
    // By hand: Tr (10, 2, -1) = cam0 (-1.9995578, 0.8899576, 9.7157206); b = K^-1 P2(:, 3) =
    // (0.0599386, -0.0011312, 0.0037798); cam2 = (-1.9396192, 0.8888264, 9.7195004), so
    // u = 718.856 * -1.9396192 / 9.7195004 + 607.1928 and v likewise.
    const auto p = gmf::data::project_to_image2(cam, Eigen::Vector3d(10, 2, -1));
    EXPECT_NEAR(p.depth, 9.7195003728889, 1e-9);
    EXPECT_NEAR(p.uv.x(), 463.7382124565438, 1e-8);
    EXPECT_NEAR(p.uv.y(), 250.95346191649725, 1e-8);
    EXPECT_NEAR(cam.T_cam_velo(0, 3) - calib.Tr_velo_to_cam(0, 3), 0.059938577872451784, 1e-12);
    EXPECT_TRUE(p.in_image);  // size unknown: in front is enough
    // The same through P2 * Tr directly.
    const Eigen::Vector3d h = calib.P[2] * (calib.Tr_velo_to_cam * Eigen::Vector4d(10, 2, -1, 1));
    EXPECT_NEAR(h.x() / h.z(), p.uv.x(), 1e-9);
    EXPECT_NEAR(h.y() / h.z(), p.uv.y(), 1e-9);

    cam.intrinsics.width = 1241;  // the sample image's size
    cam.intrinsics.height = 376;
    EXPECT_TRUE(gmf::data::project_to_image2(cam, Eigen::Vector3d(10, 2, -1)).in_image);
    EXPECT_FALSE(gmf::data::project_to_image2(cam, Eigen::Vector3d(10, 30, -1)).in_image);  // left
    const auto behind = gmf::data::project_to_image2(cam, Eigen::Vector3d(-10, 0, 0));
    EXPECT_LT(behind.depth, 0.0);
    EXPECT_FALSE(behind.in_image);

    gmf::io::KittiCalib no_p2 = calib;
    no_p2.has_P[2] = false;
    EXPECT_THROW(gmf::data::kitti_image2_camera(no_p2, "x/calib.txt"), gmf::FormatError);
}

TEST(KittiOdometry, ImagesOfPairedFramesAndTheirSize) {
    const fs::path root = gmf::test::scratch_dir();
    write_sequence(root, 7, 23);
    fs::create_directories(root / "sequences/07/image_2");
    gmf::ColorImage im;
    im.width = 31;
    im.height = 9;
    im.data.assign(std::size_t(31) * 9 * 3, 100);
    for (int k : {0, 10, 11, 21}) {
        char f[16];
        std::snprintf(f, sizeof f, "%06d.png", k);
        gmf::io::write_png(root / "sequences/07/image_2" / f, im);
    }
    KittiOdometryOptions o = no_icp(7);
    o.require_images = true;
    const KittiOdometryDataset ds(root, o);
    ASSERT_EQ(ds.pairs().size(), 2u);
    EXPECT_EQ(ds.pairs()[1].tgt_image, root / "sequences/07/image_2/000021.png");
    EXPECT_EQ(ds.sequence(7).camera.intrinsics.width, 31);
    EXPECT_EQ(ds.sequence(7).camera.intrinsics.height, 9);
    EXPECT_EQ(ds.load_image(7, 10).width, 31);

    fs::remove(root / "sequences/07/image_2/000021.png");
    const std::string e = error_of<gmf::IoError>([&] { KittiOdometryDataset d(root, o); });
    EXPECT_NE(e.find("000021.png"), std::string::npos) << e;
    o.require_images = false;
    EXPECT_TRUE(KittiOdometryDataset(root, o).pairs()[1].tgt_image.empty());
}

TEST(KittiOdometry, ErrorsNameTheFile) {
    const fs::path root = gmf::test::scratch_dir();
    write_sequence(root, 2, 23);
    const auto o = no_icp(2);
    const fs::path poses = root / "poses/02.txt", calib = root / "sequences/02/calib.txt";
    const std::string pose_text = gmf::io::read_file(poses);

    fs::remove(poses);
    std::string e = error_of<gmf::IoError>([&] { KittiOdometryDataset d(root, o); });
    EXPECT_NE(e.find(poses.string()), std::string::npos) << e;

    // 22 poses for 23 scans.
    gmf::io::write_file_atomic(poses, pose_text.substr(0, pose_text.rfind('\n', pose_text.size() - 2) + 1));
    e = error_of<gmf::FormatError>([&] { KittiOdometryDataset d(root, o); });
    EXPECT_NE(e.find(poses.string()), std::string::npos) << e;
    EXPECT_NE(e.find("22 poses"), std::string::npos) << e;
    gmf::io::write_file_atomic(poses, pose_text);

    const std::string calib_text = gmf::io::read_file(calib);
    fs::remove(calib);
    e = error_of<gmf::IoError>([&] { KittiOdometryDataset d(root, o); });
    EXPECT_NE(e.find(calib.string()), std::string::npos) << e;
    gmf::io::write_file_atomic(calib, calib_text);

    // An empty scan in a pair.
    const fs::path scan = root / "sequences/02/velodyne/000010.bin";
    gmf::io::write_file_atomic(scan, "");
    e = error_of<gmf::FormatError>([&] { KittiOdometryDataset d(root, o); });
    EXPECT_NE(e.find(scan.string()), std::string::npos) << e;
    EXPECT_NE(e.find("0 points"), std::string::npos) << e;
    // An empty scan outside every pair is found when it is read.
    gmf::io::write_file_atomic(scan, gmf::io::read_file(root / "sequences/02/velodyne/000009.bin"));
    const fs::path lone = root / "sequences/02/velodyne/000005.bin";
    gmf::io::write_file_atomic(lone, "");
    const KittiOdometryDataset ds(root, o);
    e = error_of<gmf::FormatError>([&] { ds.load_scan(2, 5); });
    EXPECT_NE(e.find(lone.string()), std::string::npos) << e;

    // A gap in the scans.
    fs::remove(scan);
    e = error_of<gmf::FormatError>([&] { KittiOdometryDataset d(root, o); });
    EXPECT_NE(e.find(scan.string()), std::string::npos) << e;

    KittiOdometryOptions bad = o;
    bad.window = 0;
    EXPECT_THROW(KittiOdometryDataset(root, bad), gmf::InvalidArgument);
    bad = o;
    bad.sequences.clear();
    bad.split = "nope";
    EXPECT_THROW(KittiOdometryDataset(root, bad), gmf::InvalidArgument);
}

TEST(KittiOdometry, RealScansRefineToTheEstimatedMotion) {
    const fs::path dir = gmf::test::real_data("kitti_format_samples/velodyne_patchworkpp");
    GMF_REQUIRE_DATA(dir / "000005.bin");
    const fs::path root = gmf::test::scratch_dir();
    const fs::path velo = root / "sequences/00/velodyne";
    fs::create_directories(velo);
    fs::create_directories(root / "poses");
    // Frames 0 and 1 are the two real scans (SOURCES.md §5: 000000 and 000005); frame 2 repeats
    // the second, placed 30 m ahead, only so that the rule pairs (0, 1).
    fs::create_symlink(dir / "000000.bin", velo / "000000.bin");
    fs::create_symlink(dir / "000005.bin", velo / "000001.bin");
    fs::create_symlink(dir / "000005.bin", velo / "000002.bin");
    const Eigen::Matrix4d Tr = make_Tr();
    write_calib(root / "sequences/00/calib.txt", Tr);
    // Approximate poses, ~13 cm and ~0.2 degrees off: SOURCES.md's estimate T(0 -> 5) is a
    // translation of (-3.571, 0.010, -0.004) m, and ICP finds a yaw of about -1.17 degrees.
    const Eigen::Matrix4d T_approx =
        gmf::make_transform(rot({0, 0, 1}, -1.0 * kPi / 180.0), Eigen::Vector3d(-3.45, 0.06, 0.0));
    std::vector<Eigen::Matrix4d> poses(3, Eigen::Matrix4d::Identity());
    poses[1] = Tr * gmf::inverse_rigid(T_approx) * gmf::inverse_rigid(Tr);
    poses[2](2, 3) = 30.0;
    gmf::io::write_kitti_poses(root / "poses/00.txt", poses);

    KittiOdometryOptions o;
    o.sequences = {0};
    o.progress = true;  // the bar goes to stderr
    // Coarser than the references' 0.05 m so that the test stays fast. At 0.05 m (3.4 s here) ICP
    // gives (-3.571, 0.016, 0.000) m, at 0.1 m (-3.574, 0.013, -0.001) m.
    o.icp_voxel_size = 0.25;
    const auto t0 = std::chrono::steady_clock::now();
    const KittiOdometryDataset ds(root, o);
    const double secs =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ASSERT_EQ(frames_of(ds), (Pairs{{0, 1}}));
    const auto& p = ds.pairs()[0];
    EXPECT_LT((p.T_odometry - T_approx).cwiseAbs().maxCoeff(), 1e-9);
    const Eigen::Vector3d t = p.T_gt.topRightCorner<3, 1>();
    const double yaw = std::atan2(p.T_gt(1, 0), p.T_gt(0, 0)) * 180.0 / kPi;
    std::printf("[ numbers  ] real pair: init (-3.450, 0.060, 0.000) m -> ICP (%.3f, %.3f, %.3f) m, "
                "yaw %.3f deg, fitness %.3f, %.2f s (estimate (-3.571, 0.010, -0.004))\n",
                t.x(), t.y(), t.z(), yaw, p.icp_fitness, secs);
    EXPECT_LT((t - Eigen::Vector3d(-3.571, 0.010, -0.004)).norm(), 0.05);
    EXPECT_GT(p.icp_fitness, 0.5);
}
