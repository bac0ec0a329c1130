// SPDX-License-Identifier: MIT
#include "gmf/io/kitti.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <limits>

#include "gmf/core/error.hpp"
#include "gmf/io/atomic_file.hpp"
#include "io/io_test_util.hpp"
#include "test_data.hpp"

namespace gmf::io {
namespace {

using gmf::test::throws_with;

TEST(KittiBin, RealPatchworkScans) {
    const auto dir = gmf::test::real_data("kitti_format_samples/velodyne_patchworkpp");
    GMF_REQUIRE_DATA(dir);
    const KittiScan s0 = read_kitti_bin(dir / "000000.bin");
    const KittiScan s5 = read_kitti_bin(dir / "000005.bin");
    EXPECT_EQ(s0.cloud.size(), 124668u);
    EXPECT_EQ(s5.cloud.size(), 123924u);
    ASSERT_EQ(s0.reflectance.size(), s0.cloud.size());
    EXPECT_EQ(s0.cloud.points[0],
              Eigen::Vector3d(52.89794158935547, 0.02298973873257637, 1.9979945421218872));
    EXPECT_FLOAT_EQ(s0.reflectance[0], 0.08f);
    const auto [lo, hi] = std::minmax_element(s0.reflectance.begin(), s0.reflectance.end());
    EXPECT_GE(*lo, 0.0f);
    EXPECT_LE(*hi, 0.99f + 1e-6f);
    double max_range = 0;
    for (const auto& p : s0.cloud.points) max_range = std::max(max_range, p.norm());
    EXPECT_NEAR(max_range, 79.7, 0.1);  // SOURCES.md: "the range reaches 79.7 m"
}

TEST(KittiBin, RoundTripAndErrors) {
    KittiScan scan;
    scan.cloud = gmf::test::random_cloud(50, 5, false, false);
    for (std::size_t i = 0; i < 50; ++i) scan.reflectance.push_back(float(i) / 64.0f);
    const auto dir = gmf::test::scratch_dir();
    write_kitti_bin(dir / "s.bin", scan);
    EXPECT_EQ(std::filesystem::file_size(dir / "s.bin"), 50u * 16);
    const KittiScan back = read_kitti_bin(dir / "s.bin");
    ASSERT_EQ(back.cloud.size(), 50u);
    for (std::size_t i = 0; i < 50; ++i) {
        ASSERT_EQ(back.cloud.points[i], gmf::test::as_float(scan.cloud.points[i]));
        ASSERT_EQ(back.reflectance[i], scan.reflectance[i]);
    }

    std::string bytes = read_file(dir / "s.bin");
    EXPECT_TRUE((throws_with<FormatError>([&] { parse_kitti_bin(bytes.substr(0, 797), "t.bin"); },
                                          {"t.bin", "797", "not a multiple of 16"})));
    const float nan = std::numeric_limits<float>::quiet_NaN();
    std::memcpy(&bytes[16 * 7 + 4], &nan, 4);
    EXPECT_TRUE((throws_with<FormatError>([&] { parse_kitti_bin(bytes, "t.bin"); },
                                          {"t.bin", "point 7", "non-finite"})));
    EXPECT_TRUE(parse_kitti_bin("", "empty.bin").cloud.empty());
    EXPECT_TRUE((throws_with<IoError>([&] { read_kitti_bin(dir / "none.bin"); }, {"none.bin"})));
    scan.reflectance.pop_back();
    EXPECT_TRUE((throws_with<InvalidArgument>([&] { write_kitti_bin(dir / "x.bin", scan); },
                                              {"x.bin", "49 reflectances for 50 points"})));
}

TEST(KittiCalib, RealCalibAnything) {
    const auto path = gmf::test::real_data(
        "kitti_format_samples/image_2_calibanything/calibanything_kitti_1_calib.txt");
    GMF_REQUIRE_DATA(path);
    const KittiCalib c = read_kitti_calib(path);
    EXPECT_TRUE(c.has_P[2]);
    EXPECT_FALSE(c.has_P[0]);
    EXPECT_DOUBLE_EQ(c.P[2](0, 0), 718.856);
    EXPECT_DOUBLE_EQ(c.P[2](0, 2), 607.1928);
    EXPECT_DOUBLE_EQ(c.P[2](1, 2), 185.2157);
    EXPECT_DOUBLE_EQ(c.P[2](0, 3), 45.38225);
    ASSERT_TRUE(c.has_Tr);
    EXPECT_DOUBLE_EQ(c.Tr_velo_to_cam(0, 1), -9.999672484946e-01);
    EXPECT_DOUBLE_EQ(c.Tr_velo_to_cam(2, 3), -2.921968648686e-01);
    EXPECT_EQ(c.Tr_velo_to_cam.row(3), Eigen::RowVector4d(0, 0, 0, 1));
}

TEST(KittiCalib, OdometryLayoutAndErrors) {
    std::string text;
    for (int i = 0; i < 4; ++i) {
        text += "P" + std::to_string(i) + ": 1 0 0 " + std::to_string(-i) + " 0 1 0 0 0 0 1 0\n";
    }
    text += "Tr: 0 -1 0 0 0 0 -1 0 1 0 0 -0.27\n";
    const KittiCalib c = parse_kitti_calib(text, "calib.txt");
    EXPECT_EQ(c.P[3](0, 3), -3.0);
    EXPECT_EQ(c.Tr_velo_to_cam(2, 3), -0.27);
    EXPECT_TRUE(
        (throws_with<FormatError>([&] { parse_kitti_calib("P0: 1 2 3\n", "calib.txt"); },
                                  {"calib.txt", "line 1", "expected 12 numbers", "got 3"})));
    EXPECT_TRUE(
        (throws_with<FormatError>([&] { parse_kitti_calib("D: 0\n\nP1 1 2 3\n", "calib.txt"); },
                                  {"calib.txt", "line 3", "KEY: numbers"})));
    EXPECT_TRUE((throws_with<FormatError>([&] { parse_kitti_calib("D: 0\n", "calib.txt"); },
                                          {"no P0..P3 or Tr"})));
    EXPECT_TRUE((throws_with<FormatError>(
        [&] { parse_kitti_calib(text + "Tr: 1 0 0 0 0 1 0 0 0 0 1 0\n", "calib.txt"); },
        {"line 6", "second Tr"})));
}

TEST(KittiPoses, ParseWriteAndErrors) {
    const std::string text =
        "1 0 0 0 0 1 0 0 0 0 1 0\r\n"
        "9.999978e-01 5.272628e-04 -2.066935e-03 -4.690294e-02 -5.296506e-04 9.999992e-01 "
        "-1.154865e-03 -2.839928e-02 2.066324e-03 1.155958e-03 9.999971e-01 8.586941e-01\r\n\r\n";
    const auto poses = parse_kitti_poses(text, "00.txt");
    ASSERT_EQ(poses.size(), 2u);
    EXPECT_EQ(poses[0], Eigen::Matrix4d::Identity());
    EXPECT_DOUBLE_EQ(poses[1](2, 3), 8.586941e-01);
    EXPECT_EQ(poses[1](3, 3), 1.0);
    const auto path = gmf::test::scratch_dir() / "poses.txt";
    write_kitti_poses(path, poses);
    EXPECT_EQ(read_kitti_poses(path), poses);
    EXPECT_TRUE((throws_with<FormatError>(
        [&] { parse_kitti_poses("1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0 0 1 0 0 0 0 1\n", "00.txt"); },
        {"00.txt", "line 2", "expected 12 numbers (pose 1", "got 11"})));
    EXPECT_TRUE((throws_with<FormatError>(
        [&] { parse_kitti_poses("1 0 0 0 0 1 0 0 0 0 1 inf\n", "00.txt"); },
        {"line 1", "non-finite value 'inf'"})));
}

TEST(KittiCalib, MoreErrorsAndTheObjectBenchmarkSpelling) {
    const std::string p = "0 1 2 3 4 5 6 7 8 9 10 11";
    const KittiCalib c = parse_kitti_calib(
        "R0_rect: 1 0 0\r\nTr_velo_to_cam: " + p + "\r\nP1:" + p + "\r\n", "c.txt");
    ASSERT_TRUE(c.has_Tr);
    EXPECT_TRUE(c.has_P[1]);
    EXPECT_FALSE(c.has_P[0] || c.has_P[2] || c.has_P[3]);
    EXPECT_EQ(c.Tr_velo_to_cam(1, 2), 6.0);
    EXPECT_EQ(c.Tr_velo_to_cam.row(3), Eigen::RowVector4d(0, 0, 0, 1));
    EXPECT_EQ(c.P[1](2, 3), 11.0);
    EXPECT_EQ(c.P[0], (Eigen::Matrix<double, 3, 4>::Zero()));  // absent
    struct Case {
        std::string text;
        std::vector<std::string> parts;
    };
    const std::vector<Case> cases = {
        {"P2: 1 2 3 4 5 6 7 8 9 10 11 nan\n", {"c.txt", "line 1", "non-finite value 'nan'"}},
        {"P2: " + p + "\nP2: " + p + "\n", {"c.txt", "line 2", "second P2 line"}},
        {"Tr: " + p + "\nTr_velo_to_cam: " + p + "\n", {"line 2", "second Tr"}},
        {"P0: " + p + " 12\n", {"line 1", "expected 12 numbers", "got 13"}},
        {"P3: 1 2 3 4 5 6 7 8 9 10 11 1O\n", {"line 1", "not a number: '1O'"}},
        {"", {"c.txt", "no P0..P3 or Tr line"}},
        // P4 is not a camera of the odometry benchmark: ignored, so nothing is left.
        {"P4: " + p + "\n", {"no P0..P3 or Tr line"}},
    };
    for (const Case& k : cases) {
        EXPECT_TRUE(throws_with<FormatError>([&] { parse_kitti_calib(k.text, "c.txt"); }, k.parts))
            << k.text;
    }
    EXPECT_TRUE((throws_with<IoError>(
        [&] { read_kitti_calib(gmf::test::scratch_dir() / "calib.txt"); }, {"calib.txt"})));
}

TEST(KittiPoses, MoreErrors) {
    EXPECT_TRUE(parse_kitti_poses("", "00.txt").empty());
    EXPECT_TRUE(parse_kitti_poses("\n \r\n", "00.txt").empty());
    EXPECT_TRUE((throws_with<FormatError>(
        [&] { parse_kitti_poses("1 0 0 0 0 1 0 0 0 0 1 0 0\n", "00.txt"); },
        {"00.txt", "line 1", "expected 12 numbers (pose 0", "got 13"})));
    EXPECT_TRUE((throws_with<FormatError>(
        [&] { parse_kitti_poses("\n\n1 0 0 0 0 1 0 0 0 0 1 --1\n", "00.txt"); },
        {"00.txt", "line 3", "not a number: '--1'"})));
    EXPECT_TRUE((throws_with<FormatError>(
        [&] { parse_kitti_poses("1,0,0,0,0,1,0,0,0,0,1,0\n", "00.txt"); }, {"line 1", "got 1"})));
    EXPECT_TRUE(
        (throws_with<IoError>([&] { read_kitti_poses(gmf::test::scratch_dir() / "07.txt"); },
                              {"07.txt", "cannot open"})));
    std::vector<Eigen::Matrix4d> bad(1, Eigen::Matrix4d::Identity());
    bad[0](0, 3) = std::numeric_limits<double>::infinity();
    EXPECT_TRUE((throws_with<InvalidArgument>(
        [&] { write_kitti_poses(gmf::test::scratch_dir() / "w.txt", bad); },
        {"w.txt", "pose 0 is not finite"})));
}

}  // namespace
}  // namespace gmf::io
